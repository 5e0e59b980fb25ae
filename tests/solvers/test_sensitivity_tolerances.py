"""The forward directions' own absolute tolerance (``sensitivities(fsens_abstol=)``): CasADi
3.8 integrates the directions as states of an augmented DAE, so IDAS's error test holds
them to the states' abstol unless told otherwise, and CasADi's ``fsens_err_con`` changes
nothing (docs/optimisation.md, "The target on the sample consist")."""

import numpy as np
import pytest
from ltdmodel.components.train.train import Train

import ltdmodel as ltd
from ltdmodel.solvers.sensitivity import Final, sensitivities

PARAMS = ["veh2.davis_a", "veh3.davis_a", "veh1.mass"]
OUTPUTS = [Final("cpl1.f"), Final("veh1.v")]


@pytest.fixture(scope="module")
def rake():
    """Three C80 wagons coasting from 72 km/h: the couplers settle to the differences of
    the Davis constant terms."""
    train = Train.from_types(["C80", "C80", "C80"], v0=20.0, params={"t_brake": 1e3},
                             name="rake")
    return ltd.compile(train)


def run(model, **options):
    return sensitivities(model, [0.0, 40.0], OUTPUTS, PARAMS, method="forward", **options)


def test_a_looser_tolerance_of_the_directions_takes_fewer_steps(rake):
    exact = run(rake, reltol=1e-10, abstol=1e-12).jacobian
    default, loose = run(rake), run(rake, fsens_abstol=1e-4)
    np.testing.assert_allclose(default.jacobian, exact, rtol=1e-3)
    np.testing.assert_allclose(loose.jacobian, exact, rtol=1e-2)
    assert loose.stats["nsteps"] < 0.6 * default.stats["nsteps"]
    np.testing.assert_allclose(loose.values, default.values, rtol=1e-6, atol=1e-3)  # N, m/s


def test_casadis_fsens_err_con_changes_nothing(rake):
    default, off = run(rake), run(rake, fsens_err_con=False)
    assert off.stats["nsteps"] == default.stats["nsteps"]
    np.testing.assert_array_equal(off.jacobian, default.jacobian)
