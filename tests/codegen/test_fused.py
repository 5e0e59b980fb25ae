"""The fused residual and Jacobian (ltdmodel.codegen.fused): the same floating-point
operations as the MX path of the kernels, so the same values to the last bit, on one
thread or two, and in a forked child."""

import multiprocessing
import shutil

import casadi as ca
import numpy as np
import pytest
from ltdmodel.components.train.brake_commands import BrakeCommand
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track

import ltdmodel as ltd
from ltdmodel import config
from ltdmodel.codegen import fused, library
from ltdmodel.errors import ModelError
from ltdmodel.modelling.translational import Compliant, Mass
from tests.solvers.test_sensitivity import damped_chain_system

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")

ROUTE = Track([0.0, 500.0, 510.0, 2000.0], [0.0, 0.0, -10.0, -10.0],
              curve_distance=[0.0, 100.0], radius=[0.0, 600.0], width=2.0)


def wedge_calibrated():
    """Wedge gears, the calibrated brake, two locomotives, a route with a curve."""
    return Train.from_types(["HXD1", "C80", "C80", "HXD1", "C80", "TAIL"], v0=10.0,
                            track=ROUTE, params={"reduction": 170e3})


def lookup_pneumatic():
    """Lookup-table gears, the pneumatic brake in emergency, the same route."""
    return Train("t", ["HXD1", "C80", "C80", "C80", "TAIL"], brake="pneumatic", v0=10.0,
                 gear="lookup", track=ROUTE, brake_commands=[BrakeCommand(0.5, "emergency")])


def wedge_pneumatic_service():
    """Wedge gears, the pneumatic brake in a service application: the tail's vent valve
    has nothing to act on (its template has no inputs, its outputs are constants)."""
    return Train("t", ["HXD1", "C80", "C80", "C80", "TAIL"], brake="pneumatic", v0=10.0,
                 brake_commands=[BrakeCommand(0.5, "service", reduction=100e3)])


def maxwell_chain(n=4):
    """Masses, spring-dampers and a Maxwell element, whose inner node is an algebraic
    unknown (nz > 0: the alg output and the z blocks of the Jacobian)."""
    return damped_chain_system(n)


def points(model, n=3):
    """(t, xs, z) at perturbed states."""
    rng = np.random.default_rng(7)
    for k in range(n):
        xs = model.state_start / model.state_nominal
        xs = xs * (1 + 0.05 * rng.standard_normal(model.nx)) + 0.01 * rng.standard_normal(
            model.nx)
        z = model.alg_start + 0.1 * rng.standard_normal(model.nz)
        yield 3.7 * k, xs, z


def evaluate(daeF, jacF, model, t, xs, z):
    p = model.parameter_vector()
    res = [v.full().ravel() for v in daeF(t, xs, z, p, [])]
    jac = [(v.sparsity(), np.array(v.nonzeros())) for v in jacF(t, xs, z, p, [])]
    return res, jac


def assert_identical(a, b):
    (ra, ja), (rb, jb) = a, b
    for u, v in zip(ra, rb):
        assert np.array_equal(u, v)  # ==, not allclose
    for (su, u), (sv, v) in zip(ja, jb):
        assert su == sv and np.array_equal(u, v)


@pytest.fixture
def two_threads():
    """The fused libraries set to two threads for the test, then back to the setting."""
    library.set_threads(2)
    yield
    library.set_threads(None)


@pytest.mark.slow
@pytest.mark.parametrize("build", [wedge_calibrated, lookup_pneumatic, wedge_pneumatic_service,
                                   maxwell_chain],
                         ids=["wedge-calibrated-route", "lookup-pneumatic-route",
                              "wedge-pneumatic-service", "maxwell-algebraic"])
def test_the_fused_library_is_the_mx_path_bit_for_bit(build, codegen_cache, two_threads):
    model = ltd.compile(build())
    old = library.grouped_library_functions(model, fused=False)
    new = library.grouped_library_functions(model)
    f_old, why_old = library.grouped_dae_function(model, fused=False)
    f_new, why = library.grouped_dae_function(model)
    assert "fused program" in why and "fused program" not in why_old
    # the fused residual declares the sparsity the MX graph had: the integrator's DAE
    for i in range(4):
        for o in range(2):
            assert f_new.jac_sparsity(o, i) == f_old.jac_sparsity(o, i)
    for t, xs, z in points(model):
        ref = evaluate(*old, model, t, xs, z)
        assert np.all(np.isfinite(ref[0][0]))
        for n in (2, 1):
            library.set_threads(n)
            assert_identical(evaluate(*new, model, t, xs, z), ref)


@pytest.mark.slow
def test_one_and_two_threads_integrate_the_same_run(codegen_cache):
    model = ltd.compile(lookup_pneumatic())
    t = np.linspace(0.0, 2.0, 201)
    runs = []
    for codegen, n in (({"fused": False}, 1), ({}, 1), ({}, 2)):
        library.set_threads(n)
        try:
            res = ltd.simulate(model, t, codegen=codegen, progress=False)
        finally:
            library.set_threads(None)
        runs.append(res)
    assert "fused program" not in runs[0].stats["backend_reason"]
    assert "fused program" in runs[2].stats["backend_reason"]
    assert runs[0]["brk4.p"][-1] > runs[0]["brk4.p"][0] + 50e3  # the emergency applied
    for res in runs[1:]:
        assert res.stats["nsteps"] == runs[0].stats["nsteps"]
        assert np.array_equal(res.x, runs[0].x)


def _child(queue, args):
    """In a forked child: the parent's library, called again (it starts its own worker)."""
    daeF = library.grouped_library_functions(_MODEL[0])[0]
    queue.put(daeF(*args)[0].full().ravel().tolist())


_MODEL = []


@pytest.mark.slow
def test_a_forked_child_runs_the_library_and_returns(codegen_cache, two_threads):
    model = ltd.compile(maxwell_chain())
    _MODEL[:] = [model]
    daeF = library.grouped_library_functions(model)[0]
    t, xs, z = next(points(model))
    args = (t, xs, z, model.parameter_vector(), [])
    here = daeF(*args)[0].full().ravel()  # the parent's worker thread has run
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_child, args=(queue, args))
    child.start()
    got = queue.get(timeout=60)
    child.join(timeout=60)
    assert child.exitcode == 0
    assert np.array_equal(np.array(got), here)


class CalledSpring(Compliant):
    """A spring whose force law is a call of a CasADi Function (never inlined): a call
    node, which the kernels do not write."""

    def __init__(self, name, c):
        super().__init__(name)
        c = self.parameter("c", c, "N/m", "stiffness", positive=True)
        s = ca.SX.sym("s")
        law = ca.Function("law", [s], [ca.sinh(s)], {"never_inline": True})
        self.equation(self.f == c * law.call([self.s_rel], False, True)[0])


def test_a_template_without_a_kernel_keeps_the_mx_path(codegen_cache):
    sys = ltd.System("called")
    m1, m2 = sys.add(Mass("m1", m=1000.0, v0=1.0)), sys.add(Mass("m2", m=1000.0))
    sp = sys.add(CalledSpring("spring", c=1e6))
    sys.connect(m1.flange_b, sp.flange_a)
    sys.connect(sp.flange_b, m2.flange_a)
    model = ltd.compile(sys)
    program = model.grouped.jacobian_program(model.state_nominal, np.ones(model.nx))
    with pytest.raises(fused.NotFused, match=f"SX operation {ca.OP_CALL} is not written"):
        fused.program(model, program, "called")
    f, why = library.grouped_dae_function(model)
    assert f is not None and "vectorised kernels" in why and "fused program" not in why


def test_the_number_of_threads_is_a_setting(monkeypatch):
    monkeypatch.setenv("LTDMODEL_THREADS", "1")
    assert config.threads() == 1 and library.threads() == 1
    library.set_threads(2)
    try:
        assert library.threads() == 2  # set_threads wins over the environment
    finally:
        library.set_threads(None)
    assert library.threads() == 1
    monkeypatch.setenv("LTDMODEL_THREADS", "two")
    with pytest.raises(ModelError) as err:
        config.threads()
    assert str(err.value) == "LTDMODEL_THREADS must be a whole number >= 1, got 'two'"
    monkeypatch.delenv("LTDMODEL_THREADS")
    monkeypatch.setattr(config.os, "sched_getaffinity", lambda pid: {0})
    assert config.threads() == 1
    monkeypatch.setattr(config.os, "sched_getaffinity", lambda pid: {0, 1, 2})
    assert config.threads() == 2


def test_a_group_without_inputs_is_filled_with_its_constant_outputs():
    """A service run's tail vent valve has no inputs: the fused program writes its outputs
    (CasADi's values of its constant template) into W instead of keeping the MX path."""
    model = ltd.compile(wedge_pneumatic_service())
    empty = [g for g in model.grouped.groups if not g.n_in]
    assert empty, "the service train's tail vent valve should have no inputs"
    pos, val = fused.constant_groups(model)
    assert pos.size == sum(g.n * g.n_out for g in empty)
    assert np.all(np.isfinite(val))
