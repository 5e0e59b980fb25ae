"""Train composition, consist files, locomotives and track (small trains, fast)."""

import casadi as ca
import numpy as np
import pytest
from ltdmodel.components.data.consist import load_consist
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track

import ltdmodel as ltd
from ltdmodel.compiler import ordering

KMH = 1 / 3.6


def evaluate(model, name, state=None, params=None, t=0.0):
    """A named quantity at a state (dict of state name -> value) without integrating."""
    x = model.state_vector(state)
    p = model.parameter_vector(params)
    f = ca.Function("f", [model.x, model.z, model.p, model.t], [model.expression(name)])
    return float(f(x, model.alg_start, p, t))


# -- composition ------------------------------------------------------------------------------

def test_from_types_distributed_power(monkeypatch):
    types = ["HXD1"] + ["C80"] * 4 + ["HXD1"] + ["C80"] * 3 + ["HXD1"] + ["C80"] * 2 + ["TAIL"]
    tr = Train.from_types(types, gear="wedge", v0=10.0)
    assert tr.n_vehicles == 12 and tr.has_tail_device
    assert [tr.roles[i] for i in sorted(tr.roles)] == ["master", "remote", "remote"]
    assert len(tr.locomotives) == 3 and len(tr.brakes) == 9 and len(tr.couplings) == 11
    assert tr.wagon_number[:6] == [None, 1, 2, 3, 4, None]
    assert tr.length == pytest.approx(3 * 35.222 + 9 * 12.0)
    model = ltd.compile(tr)
    # train-wide parameters are declared once
    for name in ("h1", "h2", "h3", "theta", "gap", "wave_speed", "slave_lag", "tail_lag",
                 "reduction", "t_brake", "reduction_rate"):
        assert name in model.parameter_names
    assert not any(n.endswith(".h1") for n in model.parameter_names)
    # flatten's order (the state order's window 1) has the states in the order vehicles
    # and couplings were added (banded Jacobian); the compiled order moves them within it
    monkeypatch.setattr(ordering, "WINDOW", 1)
    flat = ltd.compile(tr)
    assert sorted(flat.state_names) == sorted(model.state_names)
    order = [n.split(".")[0] for n in flat.state_names]
    # (each coupling right after the vehicle behind it and that vehicle's brake)
    assert order.index("veh1") < order.index("veh2") < order.index("brk2")
    assert order.index("brk2") < order.index("cpl1") < order.index("veh3")
    # a brake wave from all three locomotives and the tail device
    assert [r for r, _, _ in tr.pipe.devices] == ["master", "slave", "slave", "tail"]


def test_adjacent_locomotives_use_the_lookup_table_unit():
    tr = Train.from_types(["HXD1", "HXD1"] + ["C80"] * 3, gear="wedge")
    assert type(tr.couplings[0]).__name__ == "LookupTableGear"
    assert type(tr.couplings[1]).__name__ == "WedgeSpringGear"


def test_unknown_type_and_misplaced_tail():
    with pytest.raises(ValueError, match=r"vehicle 2: unknown vehicle type 'C81'"):
        Train.from_types(["HXD1", "C81"])
    with pytest.raises(ValueError, match="tail device can only be the last entry"):
        Train.from_types(["HXD1", "TAIL", "C80"])
    with pytest.raises(ValueError, match="unknown parameter 'wave_sped'"):
        Train.from_types(["HXD1", "C80"], params={"wave_sped": 200.0})


def test_coasting_train_keeps_its_speed_and_has_no_coupler_forces():
    tr = Train.from_types(["HXD1"] + ["C80"] * 5, v0=20.0, gear="lookup")
    res = ltd.simulate(ltd.compile(tr), np.linspace(0, 5, 51), reltol=1e-6, abstol=1e-8)
    assert res.final("s_head") == pytest.approx(100.0, rel=0.01)
    assert max(np.abs(res[n]).max() for n in tr.coupling_force_names()) < 20e3  # Davis only


# -- consist files ----------------------------------------------------------------------------

def test_builtin_consist_is_the_papers_train():
    from ltdmodel.studies.rigs import consist_path

    tr = Train.from_toml(consist_path())
    assert tr.n_vehicles == 212 and tr.has_tail_device
    assert sum(k == "wagon" for k in tr.kinds) == 210
    assert tr.kinds[0] == tr.kinds[106] == "locomotive"
    assert tr.roles == {0: "master", 106: "remote"}
    assert tr.P  # parameters applied from the file
    assert tr.length == pytest.approx(210 * 12 + 2 * 35.222)


def test_study_train_spreads_wagons_behind_locomotives():
    """full-braking's --wagons / --locomotives: wagons split as evenly as possible behind
    the locomotives, the first the master, the tail device kept, bad splits refused."""
    from ltdmodel.studies.rigs import build_train, consist_path

    tr = build_train("wedge", 10, locomotives=3)
    assert tr.kinds == (["locomotive"] + ["wagon"] * 3 + ["locomotive"] + ["wagon"] * 4
                        + ["locomotive"] + ["wagon"] * 3)
    assert tr.roles == {0: "master", 4: "remote", 9: "remote"}
    assert tr.has_tail_device
    assert build_train("wedge", 210).kinds == Train.from_toml(consist_path()).kinds
    with pytest.raises(ValueError, match="need at least one locomotive and one wagon behind "
                                         "each, got 4 locomotives for 3 wagons"):
        build_train("wedge", 3, locomotives=4)


def write(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


GOOD = '''name = "t"
initial_speed_kmh = 36.0

[brake]
slave_lag_s = 2.0

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 3
'''


def test_consist_loader_reads_units(tmp_path):
    spec = load_consist(write(tmp_path, GOOD))
    assert spec.v0 == pytest.approx(10.0)
    assert spec.params == {"slave_lag": 2.0}
    assert [v.type for v in spec.vehicles] == ["HXD1", "C80", "C80", "C80"]


@pytest.mark.parametrize("text, message", [
    (GOOD.replace('type = "C80"', 'type = "C81"'),
     "c.toml, line 11: unknown vehicle type 'C81' (known: C80, HXD1, TAIL, train-tail-device)"),
    (GOOD.replace("slave_lag_s = 2.0", "slave_lag_ms = 2000"),
     "c.toml, line 5: 'slave_lag_ms' has the wrong unit (ms): write 'slave_lag_s' (unit s)"),
    (GOOD.replace("initial_speed_kmh = 36.0", "initial_speed_mps = 10.0"),
     "c.toml, line 2: 'initial_speed_mps' has the wrong unit (mps): write "
     "'initial_speed_kmh' (unit kmh)"),
    (GOOD.replace('type = "HXD1"\n', 'count = 1\n'),
     "c.toml, line 7: [[vehicles]] entry has no field 'type'"),
    (GOOD.replace("count = 3", "count = 0"),
     "c.toml, line 12: 'count' must be a whole number >= 1, not 0"),
    (GOOD.replace("slave_lag_s = 2.0", 'slave_lag_s = "2 s"'),
     "c.toml, line 5: 'slave_lag_s' must be a number (the unit is in the key name), not '2 s'"),
    (GOOD.replace('name = "t"\n', ''),
     "c.toml, line 1: missing field 'name' at the top level"),
    (GOOD.replace("[brake]", "[brakes]"),
     "c.toml, line 4: unknown key 'brakes' in the top level (known: brake, catalogue, "
     "couplings, description, driving, gear, hand_brakes, initial_position_m, "
     "initial_speed_kmh, name, route, schedule, start, tail, vehicles)"),
    (GOOD.replace("count = 3", "count = 3\nrole = \"slave\""),
     "c.toml, line 13: 'role' applies to locomotives only, not to 'C80'"),
])
def test_consist_loader_errors_name_the_line(tmp_path, text, message):
    with pytest.raises(ValueError) as err:
        load_consist(write(tmp_path, text))
    assert str(err.value) == message


def test_consist_loader_never_executes_code(tmp_path):
    text = GOOD.replace('name = "t"', 'name = "__import__(\'os\').system(\'echo x\')"')
    with pytest.raises(ValueError, match="line 1: 'name' must be an identifier string"):
        load_consist(write(tmp_path, text))


# -- locomotive -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def loco_model():
    tr = Train.from_types(["HXD1", "C80"], v0=0.0, params={"effort0": 0.0})
    return tr, ltd.compile(tr)


def test_adhesion_limits_the_starting_traction(loco_model):
    _, model = loco_model
    # 0.35 x 200 t x g = 686.7 kN < 760 kN of the curve
    f = evaluate(model, "loco1.traction_available", {"veh1.v": 0.0})
    assert f == pytest.approx(0.35 * 200e3 * 9.81, rel=0.01)
    full = evaluate(model, "loco1.force", {"veh1.v": 0.0, "loco1.u": 1.0})
    assert full == pytest.approx(0.35 * 200e3 * 9.81, rel=0.01)
    # at 70 km/h the curve (494 kN) is below the adhesion limit
    f70 = evaluate(model, "loco1.force", {"veh1.v": 70 * KMH, "loco1.u": 1.0})
    assert f70 == pytest.approx(494e3, rel=0.01)


def test_dynamic_brake_curve_at_speed(loco_model):
    _, model = loco_model
    for v_kmh, expected in ((50.0, 461e3), (100.0, 345.6e3), (120.0, 288e3)):
        f = evaluate(model, "loco1.force", {"veh1.v": v_kmh * KMH, "loco1.u": -1.0})
        assert f == pytest.approx(-expected, rel=0.01), v_kmh
    half = evaluate(model, "loco1.force", {"veh1.v": 50 * KMH, "loco1.u": -0.5})
    assert half == pytest.approx(-0.5 * 461e3, rel=0.01)
    assert evaluate(model, "loco1.force", {"veh1.v": 0.0, "loco1.u": -1.0}) == pytest.approx(
        0.0, abs=1.0)
    assert evaluate(model, "loco1.force", {"veh1.v": 20.0, "loco1.u": 0.0}) == 0.0


def test_effort_ramps_at_the_rate_limit():
    tr = Train.from_types(["HXD1"] + ["C80"] * 3, v0=15.0, efforts=[(2.0, -1.0)])
    res = ltd.simulate(ltd.compile(tr), np.linspace(0, 20, 201), reltol=1e-6, abstol=1e-8)
    u = res["loco1.u"]
    k = (res.t > 4) & (res.t < 10)
    assert np.gradient(u, res.t)[k].mean() == pytest.approx(-0.1, rel=0.05)  # 0.1 /s
    assert res.final("loco1.u") == pytest.approx(-1.0, abs=0.01)


def test_slave_follows_the_master_after_the_radio_lag():
    tr = Train.from_types(["HXD1"] + ["C80"] * 3 + ["HXD1"], v0=15.0, efforts=[(3.0, -1.0)])
    res = ltd.simulate(ltd.compile(tr), np.linspace(0, 12, 1201), reltol=1e-6, abstol=1e-8)
    t_m = res.t[np.argmax(res["loco1.u"] < -0.2)]
    t_s = res.t[np.argmax(res["loco5.u"] < -0.2)]
    assert t_s - t_m == pytest.approx(3.5, abs=0.02)  # Table 2: 3.5 s


# -- track ------------------------------------------------------------------------------------

def test_grade_and_curve_force_at_each_vehicle_position():
    track = Track([0.0, 500.0, 510.0, 2000.0], [0.0, 0.0, -10.0, -10.0],
                  curve_distance=[0.0, 100.0], radius=[0.0, 600.0], width=2.0)
    tr = Train.from_types(["HXD1"] + ["C80"] * 3, v0=10.0, track=track)
    model = ltd.compile(tr)
    # head at 800 m: every vehicle on the -10 per mille grade and a 600 m curve (1 N/kN);
    # each vehicle's track position is its own state, trk{k}.s (components.track)
    def at(head):
        return {"s_head": head, **{f"veh{k}.v": 10.0 for k in range(1, 5)},
                **{f"trk{k}.s": head - tr.offsets[k - 1] for k in range(1, 5)}}

    state = at(800.0)
    for k, m in ((1, 200e3), (3, 100e3)):
        g = evaluate(model, f"trk{k}.grade_force", state)
        assert g == pytest.approx(m * 9.81 * 10 / 1000, rel=1e-3)  # downhill pushes
        c = evaluate(model, f"trk{k}.curve_force", state)
        assert c == pytest.approx(-m * 9.81 * 1.0 / 1000, rel=1e-3)
    # head at 540 m: vehicle 1 (centre 17.6 m behind the head's front) is on the grade,
    # vehicle 3 (centre 35.2 + 12 + 6 = 53.2 m behind) is still on the level
    state = at(540.0)
    assert evaluate(model, "trk1.gradient", state) == pytest.approx(-10.0, abs=0.01)
    assert evaluate(model, "trk3.gradient", state) == pytest.approx(0.0, abs=0.01)
    assert evaluate(model, "trk3.position", state) == pytest.approx(540.0 - 53.222)


def test_brake_components_name_the_train_parameters_they_take():
    """A Train passes each brake component the train-wide parameters it declares
    (train_parameters): each is a parameter of the table and a keyword of the component."""
    import inspect

    from ltdmodel.components.brakes.brake_cylinder import BrakeCylinder
    from ltdmodel.components.brakes.brake_pipe import BrakePipe
    from ltdmodel.components.brakes.command_pipe import CommandedBrakePipe
    from ltdmodel.components.brakes.control_valve import ControlValve
    from ltdmodel.components.brakes.loco_brake import LocoBrake
    from ltdmodel.components.train.spec import PARAMETERS

    for cls in (BrakePipe, CommandedBrakePipe, ControlValve, BrakeCylinder, LocoBrake):
        keywords = inspect.signature(cls).parameters
        assert set(cls.train_parameters) <= set(PARAMETERS), cls.__name__
        assert set(cls.train_parameters) <= set(keywords), cls.__name__
    train = Train.from_types(["C80", "C80"], v0=1.0)
    cylinder = train.brakes[0]
    # the cylinder's time constant is the train's symbol, not a parameter of its own
    assert "apply_time_constant" not in cylinder.declared_parameters()
    assert "apply_time_constant" in train.declared_parameters()
