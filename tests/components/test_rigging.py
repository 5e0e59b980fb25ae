"""Rigging per vehicle type (issue 24, item 1): net braking ratio, efficiency table,
return spring, shoe friction by name or table, hand brakes; against closed forms."""

import numpy as np
import pytest
from ltdmodel.components.data.catalogue import brake_data, load_catalogue
from ltdmodel.components.data.consist import load_consist
from ltdmodel.components.train.spec import VehicleSpec
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track
from ltdmodel.components.vehicles.vehicle import G

from ltdmodel.errors import InputFileError, ModelError

BODY = """
kind = "wagon"
mass_t = 100.0
length_m = 12.0
axles = 4
draft_gear = "MT-2"
{extra}

[{name}.resistance]
a_N_per_kN = 0.92
b_N_per_kN_per_kmh = 0.0048
c_N_per_kN_per_kmh2 = 0.000125
starting_N_per_kN = 5.0

[{name}.brake]
cylinders = 1
cylinder_diameter_mm = 254.0
shoes = 8
shoe_type = "high-friction composite"
{brake}
"""


def wagon(tmp_path, name="C80N", brake="net_braking_ratio = 0.12\nrigging_efficiency = 0.9",
          extra="", file="vehicles.toml"):
    """A user catalogue folder with one wagon type (test data) and its catalogue."""
    folder = tmp_path / "cat"
    folder.mkdir(exist_ok=True)
    (folder / file).write_text(f"[{name}]" + BODY.format(name=name, extra=extra, brake=brake))
    return load_catalogue(folder)


FULL_SERVICE = float(brake_data().cylinder_target(brake_data().full_service_reduction))
SPRING_AND_TABLE = """net_braking_ratio = 0.12
return_spring_N = 1500.0
[C80N.brake.rigging_efficiency]
cylinder_pressure_kPa = [0.0, 100.0, 300.0]
efficiency = [0.6, 0.8, 0.9]"""


def test_rigging_ratio_from_the_net_braking_ratio(tmp_path):
    b = wagon(tmp_path, brake=SPRING_AND_TABLE).vehicle_type("C80N").brake
    area = np.pi * 0.254**2 / 4
    # NBR = ratio eta(p_fs) (p_fs A - F_s) / (m g), eta 0.9 beyond 300 kPa
    assert b.rigging_ratio == pytest.approx(0.12 * 100e3 * G / (0.9 * (FULL_SERVICE * area
                                                                       - 1500.0)), rel=1e-12)
    assert b.total_shoe_force(FULL_SERVICE) == pytest.approx(0.12 * 100e3 * G, rel=1e-12)
    # the built-in C80 (rigging ratio given) states its implied ratio
    c80 = load_catalogue(tmp_path / "cat").vehicle_type("C80").brake
    assert c80.net_braking_ratio == pytest.approx(
        7.7 * 0.9 * area * FULL_SERVICE / (100e3 * G), rel=1e-12)


def test_full_service_force_is_nbr_times_weight_times_friction(tmp_path):
    cat = wagon(tmp_path, brake=SPRING_AND_TABLE)
    train = Train.from_types(["C80N", "C80N"], catalogue=cat, gear="lookup", v0=80 / 3.6,
                             params={"reduction": 170e3, "apply_time_constant": 0.2})
    res = train.simulate(20.0, dt=0.5)
    p, v, F = res["brk1.p"][-1], res["veh1.v"][-1], res["brk1.force"][-1]
    b = cat.vehicle_type("C80N").brake
    # the valve's smoothed table settles 0.4 % short of 425 kPa: that share of the NBR
    short = b.total_shoe_force(p) / b.total_shoe_force(FULL_SERVICE)
    assert short == pytest.approx(1.0, abs=6e-3)
    phi = brake_data().shoe_friction(v)
    assert F == pytest.approx(0.12 * 100e3 * G * phi * short, rel=1e-3)
    # below full service the shoe force is the rigging's law: eta(p) (p A - F_s) ratio
    mid = (res["brk1.p"] > 50e3) & (res["brk1.p"] < 350e3)
    assert mid.sum() >= 3
    expected = [b.total_shoe_force(pk) for pk in res["brk1.p"][mid]]
    np.testing.assert_allclose(res["brk1.shoe_force"][mid], expected, rtol=5e-3)


def test_friction_table_per_type(tmp_path):
    brake = ("rigging_ratio = 7.7\nrigging_efficiency = 0.9\n[C80P.brake.shoe_friction]\n"
             "speed_kmh = [0.0, 40.0, 120.0]\ncoefficient = [0.40, 0.35, 0.30]")
    cat = wagon(tmp_path, name="C80P", brake=brake)
    train = Train.from_types(["C80P", "C80P"], catalogue=cat, gear="lookup", v0=90 / 3.6,
                             params={"reduction": 170e3, "apply_time_constant": 0.2})
    res = train.simulate(20.0, dt=0.5)
    late = res.t > 10
    phi = res["brk1.force"][late] / res["brk1.shoe_force"][late]
    np.testing.assert_allclose(phi, np.interp(3.6 * res["veh1.v"][late], [0, 40, 120],
                                              [0.40, 0.35, 0.30]), rtol=2e-3)


def test_ratio_and_nbr_that_disagree(tmp_path):
    with pytest.raises(ModelError) as err:
        wagon(tmp_path, brake="rigging_ratio = 7.7\nnet_braking_ratio = 0.12\n"
                              "rigging_efficiency = 0.9")
    ratio = 0.12 * 100e3 * G / (0.9 * FULL_SERVICE * np.pi * 0.254**2 / 4)
    assert str(err.value) == (
        f"vehicles.toml, [C80N]: brake.rigging_ratio = 7.7 disagrees with net_braking_ratio "
        f"= 0.12, which gives rigging_ratio = {ratio:.6g} at the full-service cylinder "
        "pressure 425 kPa on 100 t: give one of them, or make them agree within 1%")


@pytest.mark.parametrize("brake, message", [
    ("rigging_efficiency = 0.9", "brake.rigging_ratio is missing (give rigging_ratio or "
                                 "net_braking_ratio)"),
    ("rigging_ratio = 7.7\nrigging_efficiency = 0.9\nshoe_friction = \"cast\"",
     "brake.shoe_friction must be one of rational, not 'cast'"),
    ("rigging_ratio = 7.7\n[C80N.brake.rigging_efficiency]\ncylinder_pressure_kPa = [0.0, "
     "100.0]\nefficiency = [0.5, 1.2]", "brake.rigging_efficiency.efficiency must lie in "
                                        "(0, 1] at every point"),
])
def test_bad_rigging_named(tmp_path, brake, message):
    with pytest.raises(ModelError) as err:
        wagon(tmp_path, brake=brake)
    assert str(err.value) == f"vehicles.toml, [C80N]: {message}"


def hand_braked(tmp_path, per_mille, holding_ratio):
    """A single hand-braked wagon at rest on a falling grade, its hand brake
    ``holding_ratio`` times the shoe force that holds it: K phi(0) = ratio m g i / 1000."""
    K = holding_ratio * 100e3 * G * per_mille / 1000 / brake_data().shoe_friction(0.0)
    cat = wagon(tmp_path, name="C80H", brake="rigging_ratio = 7.7\nrigging_efficiency = 0.9",
                extra=f"hand_brake_kN = {K / 1e3!r}")
    track = Track(distance=[0.0, 1e4], gradient=[-per_mille, -per_mille])
    train = Train.from_types([VehicleSpec("C80H", hand_brake=True)], catalogue=cat,
                             gear="lookup", track=track, s0=100.0)
    return train, train.simulate(10.0, dt=0.5), K


def test_hand_brake_holds_on_a_grade(tmp_path):
    train, res, _ = hand_braked(tmp_path, 20.0, 2.0)
    # r = m g i / (K phi(0)) = 1/2: it creeps at w r / sqrt(1 - r^2), w = brake_speed_width
    creep = 1e-3 * 0.5 / np.sqrt(1 - 0.25)
    assert res["veh1.v"].max() <= creep * 1.001
    assert res["veh1.v"][-1] == pytest.approx(creep, rel=1e-2)  # resistance faded at creep
    assert res["s_head"][-1] - 100.0 < 10.0 * creep


def test_hand_brake_too_weak_runs_away(tmp_path):
    _, res, K = hand_braked(tmp_path, 20.0, 0.5)
    v = res["veh1.v"][-1]
    vm = v / 2  # the friction and resistance at the mean speed (both nearly linear in v)
    R = 100e3 * G / 1000 * (0.92 + 0.0048 * 3.6 * vm)
    a = (100e3 * G * 0.020 - K * brake_data().shoe_friction(vm) - R) / 100e3
    assert v == pytest.approx(a * 10.0, rel=1e-2)


def test_hand_brakes_in_a_consist(tmp_path):
    wagon(tmp_path, name="C80H", brake="rigging_ratio = 7.7\nrigging_efficiency = 0.9",
          extra="hand_brake_kN = 40.0")
    (tmp_path / "t.toml").write_text(
        'name = "t"\ncatalogue = "cat"\nhand_brakes = [3]\n\n[[vehicles]]\ntype = "HXD1"\n\n'
        '[[vehicles]]\ntype = "C80H"\ncount = 2\n\n[[vehicles]]\ntype = "C80H"\n'
        'hand_brake = true\n')
    train = Train.from_toml(tmp_path / "t.toml")
    assert [hb.name for hb in train.hand_brakes] == ["hbrk3", "hbrk4"]
    (tmp_path / "u.toml").write_text('name = "u"\nhand_brakes = [1]\n\n[[vehicles]]\n'
                                     'type = "HXD1"\n')
    with pytest.raises(InputFileError) as err:
        load_consist(tmp_path / "u.toml")
    assert str(err.value) == ("u.toml, line 2: 'hand_brakes' has vehicle 1 "
                              "(HXD1), whose catalogue type has no hand brake (hand_brake_kN)")
    with pytest.raises(ModelError) as err:
        Train.from_types(["HXD1", "C80"], hand_brakes=[2])
    assert str(err.value) == ("Train 'train': vehicle 2 (C80) has its hand brake applied, but "
                              "its catalogue type has no hand brake (hand_brake_kN)")


def test_the_sample_real_train_uses_a_hand_brake_a_ramp_and_the_independent_brake():
    spec = load_consist("studies/consists/real_train.toml")
    assert [i + 1 for i, v in enumerate(spec.vehicles) if v.hand_brake] == [14]
    assert any(c.ramp == ("m", 305.0) for c in spec.schedule)
    assert any(c.kind == "independent" and c.position is not None
               for c in spec.brake_commands) and spec.loco_brake
    gon = spec.catalogue.vehicle_type("GON130").brake
    assert gon.net_braking_ratio == 0.10 and gon.friction.law == "table"
    loc = spec.catalogue.vehicle_type("LOC6").loco_brake
    assert loc.gain == pytest.approx(330e3 / 300e3)


def test_a_hand_brake_entry_without_one(tmp_path):
    (tmp_path / "v.toml").write_text('name = "v"\n\n[[vehicles]]\ntype = "HXD1"\n\n'
                                     '[[vehicles]]\ntype = "C80"\nhand_brake = true\n')
    with pytest.raises(InputFileError) as err:
        load_consist(tmp_path / "v.toml")
    assert str(err.value) == ("v.toml, line 8: 'hand_brake' needs a hand brake in the "
                              "catalogue entry of 'C80' (hand_brake_kN)")


def test_the_pneumatic_brake_takes_a_types_own_rigging_and_friction_table(tmp_path):
    """The pneumatic cylinder's pressure through the type's rigging law (spring, efficiency
    table) and friction table: the calibrated brake's closed forms at the same pressure."""
    friction = ("\n[C80N.brake.shoe_friction]\nspeed_kmh = [0.0, 40.0, 120.0]\n"
                "coefficient = [0.40, 0.35, 0.30]")
    cat = wagon(tmp_path, brake=SPRING_AND_TABLE + friction)
    train = Train.from_types(["HXD1", "C80N", "C80N"], catalogue=cat, brake="pneumatic",
                             v0=80 / 3.6, params={"reduction": 170e3})
    res = train.simulate(40.0, dt=0.25)
    b = cat.vehicle_type("C80N").brake
    p, K, F = res["brk2.p"], res["brk2.cyl.shoe_force"], res["brk2.force"]
    # away from the law's smoothed corners (the spring's 29.6 kPa, the table's 100 and 300)
    away = (p > 60e3) & (np.abs(p - 100e3) > 5e3) & (np.abs(p - 300e3) > 5e3)
    assert away.sum() >= 10 and p.max() > 350e3
    np.testing.assert_allclose(K[away], [b.total_shoe_force(pk) for pk in p[away]],
                               rtol=1e-3)
    moving = away & (res["veh2.v"] > 1.0)
    assert moving.sum() >= 10
    np.testing.assert_allclose(F[moving] / K[moving],
                               np.interp(3.6 * res["veh2.v"][moving], [0, 40, 120],
                                         [0.40, 0.35, 0.30]), rtol=2e-3)
