"""Driving and starting state (issue 12): distributed power with trailing and remote
units, schedules by time and position, notches, equilibrium start."""

import numpy as np
import pytest
from ltdmodel.components.data import catalogue
from ltdmodel.components.data.catalogue import load_catalogue
from ltdmodel.components.train.schedule import Command
from ltdmodel.components.train.spec import VehicleSpec
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track

KMH = 1 / 3.6
LAG = 3.5

DP = """
name = "dp"
initial_speed_kmh = 40.0
route = "route.toml"
initial_position_m = 600.0

[driving]
initial_effort = 0.2

[brake]
slave_lag_s = 3.5

[[vehicles]]
type = "HXD1"
role = "master"

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 40

[[vehicles]]
type = "HXD1"

[[schedule]]
time_s = 2.0
effort = 0.7

[[schedule]]
position_m = 900.0
effort = -0.3

[[schedule]]
time_s = 30.0
effort = 0.4
group = "remote1"
"""

ROUTE = """
[gradient]
distance_m = [0.0, 700.0, 750.0, 3000.0]
per_mille = [0.0, 0.0, -5.0, -5.0]

[curves]
distance_m = [0.0, 800.0, 820.0]
radius_m = [0.0, 0.0, 1000.0]
"""


@pytest.fixture(scope="module")
def dp_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("dp")
    (d / "dp.toml").write_text(DP)
    (d / "route.toml").write_text(ROUTE)
    from_file = Train.from_toml(d / "dp.toml")
    track = Track([0.0, 700.0, 750.0, 3000.0], [0.0, 0.0, -5.0, -5.0],
                  curve_distance=[0.0, 800.0, 820.0], radius=[0.0, 0.0, 1000.0])
    assert from_file.brake_model == "pneumatic"  # the file names none (user guide)
    py = Train("dp", ["HXD1", "HXD1"] + ["C80"] * 40 + ["HXD1"], v0=40 * KMH, track=track,
               brake="pneumatic",
               s0=600.0, params={"slave_lag": LAG, "effort0": 0.2},
               schedule=[Command(time=2.0, effort=0.7), Command(position=900.0, effort=-0.3),
                         Command(time=30.0, effort=0.4, group="remote1")])
    return from_file, from_file.simulate(40.0), py, py.simulate(40.0)


@pytest.mark.slow
def test_dp_consist_from_toml_and_from_python_give_the_same_run(dp_runs):
    tf, rf, tp, rp = dp_runs
    assert tf.roles == tp.roles == {0: "master", 1: "trailing", 42: "remote"}
    for name in ["veh1.v", "veh43.v", "loco43.u", "s_head"] + tf.coupling_force_names()[::7]:
        assert np.allclose(rf[name], rp[name], rtol=1e-9, atol=1e-6), name
    assert rf.final("s_head") - 600.0 > 300.0  # the position command was reached


def test_trailing_unit_has_no_lag_and_the_remote_the_radio_lag(dp_runs):
    tr, res, _, _ = dp_runs
    t, master, trailing, remote = res.t, res["loco1.u"], res["loco2.u"], res["loco43.u"]
    # trainlined: the same command (equal to round-off: IDAS solves both rows in one
    # linear system, whose rounding need not treat them alike)
    assert np.abs(trailing - master).max() < 1e-12
    # the remote's effort is the master's shifted by the lag, until its own command at 30 s
    k = (t > LAG) & (t < 30.0)
    shifted = np.interp(t[k] - LAG, t, master)
    assert np.abs(remote[k] - shifted).max() < 0.01
    assert master.max() > 0.6 and remote[t < LAG].max() == pytest.approx(0.2, abs=1e-3)
    # independent command of the remote group only: master unchanged, remote towards 0.4
    assert res["loco1.command"][-1] == pytest.approx(-0.3, abs=1e-3)
    assert res["loco43.command"][-1] == pytest.approx(0.4, abs=1e-3)


NOTCHED = """
[DL8]
kind = "locomotive"
description = "a notched diesel (test data)"
mass_t = 138.0
length_m = 22.0
axles = 6
draft_gear = "QKX-100"
air_brake_modelled = false

[DL8.resistance]
a_N_per_kN = 1.2
b_N_per_kN_per_kmh = 0.0065
c_N_per_kN_per_kmh2 = 0.000279
starting_N_per_kN = 5.0

[DL8.traction]
starting_force_kN = 400.0
power_kW = 3000.0
adhesion = 0.3
notches = 8
speed_kmh = [0.0, 27.0, 100.0]
force_kN = [400.0, 400.0, 108.0]
"""


def test_notches_map_to_effort_and_are_refused_without_notches(tmp_path):
    (tmp_path / "vehicles.toml").write_text(NOTCHED)
    cat = load_catalogue(tmp_path)
    tr = Train.from_types(["DL8", "C80"], catalogue=cat, schedule=[
        Command(time=1.0, notch=6), {"time": 5.0, "notch": -2}])
    assert tr.P  # built
    from ltdmodel import compile

    model = compile(tr)
    assert model.parameters[model.parameter_index("effort1")].value == pytest.approx(6 / 8)
    assert model.parameters[model.parameter_index("effort2")].value == pytest.approx(-2 / 8)
    with pytest.raises(ValueError, match="locomotive type 'HXD1' of group 'master' has no "
                                         "notches"):
        Train.from_types(["HXD1", "C80"], schedule=[Command(time=1.0, notch=3)])
    with pytest.raises(ValueError, match="'DL8' has 8 throttle notches"):
        Train.from_types(["DL8", "C80"], catalogue=cat, schedule=[Command(time=1, notch=9)])
    with pytest.raises(ValueError, match="no locomotive group 'remote2'"):
        Train.from_types(["HXD1", "C80", "HXD1"], schedule=[
            Command(time=1.0, effort=0.5, group="remote2")])


def couplers(res, tr):
    return np.array([res[n] for n in tr.coupling_force_names()])


def test_equilibrium_start_on_level_track_has_no_start_transient():
    """Coasting at 18 km/h without effort: from equilibrium the couplings carry only the
    difference of the locomotive's and the wagons' running resistance (< 1 kN) and stay
    there; from mid-slack the slack runs in first."""
    runs = {}
    for start in ("equilibrium", "slack"):
        tr = Train.from_types(["HXD1"] + ["C80"] * 10, v0=5.0, start=start)
        res = tr.simulate(5.0, dt=0.01)
        runs[start] = (tr, couplers(res, tr))
    tr, F = runs["equilibrium"]
    assert np.abs(F).max() < 1e3
    assert np.abs(F - tr.equilibrium_forces[:, None]).max() < 100.0  # no transient
    assert np.abs(runs["slack"][1]).max() > 1.5e3


def test_equilibrium_start_on_a_grade_is_the_quasi_static_solution():
    """Half traction on a train whose rear is still on the level and whose front is on a
    10 per mille climb: at t = 0 every coupler force equals the quasi-static force of the
    train accelerating as one body, computed here from the catalogue data."""
    track = Track([0.0, 430.0, 431.0, 3000.0], [0.0, 0.0, 10.0, 10.0], width=0.5)
    v0, effort, s0 = 10.0, 0.5, 500.0
    tr = Train.from_types(["HXD1"] + ["C80"] * 10, v0=v0, start="equilibrium", track=track,
                          s0=s0, params={"effort0": effort})
    res = tr.simulate(2.0, dt=0.01)
    F0 = couplers(res, tr)[:, 0]
    # the quasi-static solution
    loco, wagon = catalogue.vehicle_type("HXD1"), catalogue.vehicle_type("C80")
    types = [loco] + [wagon] * 10
    m = np.array([t.mass for t in types])
    x = s0 - np.array(tr.offsets)
    grade = np.interp(x, [0.0, 430.0, 431.0, 3000.0], [0.0, 0.0, 10.0, 10.0])
    force = -np.array([t.resistance.force(t.mass, v0) for t in types]) - m * 9.81 * grade / 1e3
    force[0] += effort * min(loco.traction.at(v0), loco.traction.adhesion * loco.mass * 9.81)
    a = force.sum() / m.sum()
    T = np.cumsum(force - m * a)[:-1]
    assert F0 == pytest.approx(T, rel=0.01)
    assert T.min() > 20e3  # a real load on every coupling
    # the slack start has no such forces at t = 0
    slack = Train.from_types(["HXD1"] + ["C80"] * 10, v0=v0, track=track, s0=s0,
                             params={"effort0": effort})
    assert np.abs(couplers(slack.simulate(0.1, dt=0.01), slack)[:, 0]).max() < 1.0


def test_vehicle_spec_roles_in_python():
    tr = Train.from_types([VehicleSpec("HXD1"), VehicleSpec("HXD1", "remote"), "C80"])
    assert tr.roles == {0: "master", 1: "remote"}
    assert list(tr.groups) == ["master", "remote1"]
