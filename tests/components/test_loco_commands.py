"""Locomotive brake and effort from the consist (issue 24, item 2): effort ramps over a
time or a distance, by time or position, for all groups or one; the independent brake
by position, sized from the catalogue; against closed forms."""

import numpy as np
import pytest
from ltdmodel.components.data.catalogue import brake_data
from ltdmodel.components.data.consist import load_consist
from ltdmodel.components.train.brake_commands import BrakeCommand
from ltdmodel.components.train.schedule import Command
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track

from ltdmodel.errors import InputFileError, ModelError

LEVEL = Track(distance=[0.0, 5000.0], gradient=[0.0, 0.0])


def ramp(x):
    return np.clip(x, 0.0, 1.0)


def run(schedule, types=("HXD1", "C80", "C80"), t_end=40.0, **kw):
    train = Train.from_types(list(types), v0=10.0, track=LEVEL, params={"effort0": 0.5},
                             schedule=schedule, **kw)
    return train, train.simulate(t_end, dt=0.5)


@pytest.fixture(scope="module")
def ramps():
    """A ramp of each of the four kinds, one after the other."""
    return run([Command(time=2.0, effort=0.75, ramp_s=10.0),
                Command(position=250.0, effort=0.25, ramp_m=300.0),
                Command(time=30.0, effort=0.6, ramp_m=300.0),
                Command(position=1200.0, effort=0.3, ramp_s=12.0)], t_end=60.0)[1]


def test_ramps_against_their_closed_forms(ramps):
    t, s, u_cmd = ramps.t, ramps["s_head"], ramps["loco1.command"]
    t_1200 = np.interp(1200.0, s, t)  # when the head passes 1200 m
    s_30 = np.interp(30.0, t, s)  # where the head is at 30 s
    expected = (0.5 + 0.25 * ramp((t - 2.0) / 10.0) - 0.5 * ramp((s - 250.0) / 300.0)
                + 0.35 * ramp((s - s_30) * (t > 30.0) / 300.0)
                - 0.3 * ramp((t - t_1200) / 12.0))
    assert np.interp(550.0, s, t) < 30.0 and s_30 + 300.0 < 1200.0  # the ramps in turn
    # a ramp of the other kind than its trigger starts with the trigger's smooth step
    # (command_width 0.5 s): away from those two starts, the closed form within 2e-3
    away = (np.abs(t - 30.0) > 1.5) & (np.abs(t - t_1200) > 1.5)
    np.testing.assert_allclose(u_cmd[away], expected[away], atol=2e-3)
    # the effort follows at the rate limit's lag: du/dt = rate tanh((u_cmd - u) / band)
    # behind a slope of at most 0.05/s, band * atanh(0.05 / rate)
    slope = np.abs(np.gradient(expected, t)).max()
    assert slope < 0.05
    np.testing.assert_allclose(ramps["loco1.u"], u_cmd, atol=0.02 * np.arctanh(0.5) + 1e-3)


def test_a_ramp_for_one_group_comes_with_its_radio_lag():
    train, res = run([Command(time=2.0, effort=0.9, ramp_s=8.0, group="remote1")],
                     types=("HXD1", "C80", "C80", "HXD1"), t_end=20.0)
    t = res.t
    np.testing.assert_allclose(res["loco1.command"], 0.5, atol=1e-9)
    np.testing.assert_allclose(res["loco4.command"], 0.5 + 0.4 * ramp((t - 5.5) / 8.0),
                               atol=2e-3)
    # the ramp's length is a parameter: another one without a rebuild
    res = train.simulate(20.0, dt=0.5, params={"effort_ramp1": 4.0})
    np.testing.assert_allclose(res["loco4.command"], 0.5 + 0.4 * ramp((t - 5.5) / 4.0),
                               atol=2e-3)


def test_bad_ramps_named(tmp_path):
    with pytest.raises(ModelError) as err:
        Command(time=1.0, effort=0.5, ramp_s=2.0, ramp_m=5.0)
    assert str(err.value) == ("schedule command 'effort 0.5 at t = 1 s over 2 s': give at "
                              "most one of ramp_s (s) and ramp_m (m)")
    (tmp_path / "c.toml").write_text('name = "c"\n\n[[vehicles]]\ntype = "HXD1"\n\n'
                                     '[[schedule]]\ntime_s = 1.0\neffort = 0.5\n'
                                     'ramp_m = -3.0\n')
    with pytest.raises(InputFileError) as err:
        load_consist(tmp_path / "c.toml")
    assert str(err.value) == ("c.toml, line 6: c.toml: [[schedule]] 1: schedule command "
                              "'effort 0.5 at t = 1 s over -3 m': ramp_m must be a finite "
                              "number > 0 (m), not -3.0")


LOCO = """
[L6]
kind = "locomotive"
description = "a six-axle locomotive with its own brake sized (test data)"
mass_t = 180.0
length_m = 22.0
axles = 6
draft_gear = "QKX-100"

[L6.resistance]
a_N_per_kN = 1.2
b_N_per_kN_per_kmh = 0.0065
c_N_per_kN_per_kmh2 = 0.000279
starting_N_per_kN = 5.0

[L6.traction]
starting_force_kN = 500.0
power_kW = 3000.0
adhesion = 0.3
speed_kmh = [0.0, 100.0]
force_kN = [500.0, 100.0]

[L6.loco_brake]
shoe_force_kN = 400.0
at_cylinder_kPa = 320.0
"""

CONSIST = """
name = "ind"
catalogue = "cat"
initial_speed_kmh = 36.0
initial_position_m = 0.0
route = "route.toml"

[brake]
model = "calibrated"  # the calibrated loco brake's first-order law
loco_brake = true

[[brake.commands]]
position_m = 150.0
kind = "independent"
pressure_kPa = 300.0

[[vehicles]]
type = "L6"

[[vehicles]]
type = "C80"
count = 2
"""


def test_independent_brake_by_position_sized_from_the_catalogue(tmp_path):
    (tmp_path / "cat").mkdir()
    (tmp_path / "cat" / "vehicles.toml").write_text(LOCO)
    (tmp_path / "route.toml").write_text("[gradient]\ndistance_m = [0.0, 3000.0]\n"
                                         "per_mille = [0.0, 0.0]\n")
    (tmp_path / "ind.toml").write_text(CONSIST)
    train = Train.from_toml(tmp_path / "ind.toml")
    res = train.simulate(40.0, dt=0.5)
    t, s = res.t, res["s_head"]
    t_x = np.interp(150.0, s, t)  # when the head passes 150 m
    assert 10.0 < t_x < 20.0
    # the cylinder fills first-order towards 300 kPa from t_x (tau = apply time constant)
    tau = brake_data().apply_time_constant
    late = t > t_x + 3.0
    np.testing.assert_allclose(res["lbrk1.p"][late],
                               300e3 * (1 - np.exp(-(t[late] - t_x) / tau)), atol=3e3)
    assert res["lbrk1.p"][t < t_x - 3.0].max() < 1.0
    # gain from the catalogue: 400 kN at 320 kPa
    phi = np.array([brake_data().shoe_friction(v) for v in res["veh1.v"][late]])
    np.testing.assert_allclose(res["lbrk1.force"][late],
                               400e3 / 320e3 * res["lbrk1.p"][late] * phi, rtol=1e-3)


def test_independent_brake_by_position_in_python():
    train = Train.from_types(["HXD1", "C80"], v0=10.0, track=LEVEL, loco_brake=True,
                             brake_commands=[BrakeCommand(None, "independent", pressure=2e5,
                                                          position=60.0)])
    res = train.simulate(12.0, dt=0.5)
    s = res["s_head"]
    np.testing.assert_allclose(res["lbrk1.target"],
                               2e5 * 0.5 * (1 + np.tanh((s - 60.0) / 5.0)), rtol=1e-6,
                               atol=1e-3)
