"""The pneumatic brake (components/brakes/pneumatic): a closed brake system conserves its
air; one wagon's distributor valve through charge, service, lap, release and emergency; the
auxiliary reservoir and cylinder equalise on the p V balance of the catalogue's volumes; a
brake wave runs along a short train in order and no faster than sound; the brake-timing
JSON keys of both brake models; the --brake option; the errors of bad input.  Small trains
only (a few wagons)."""

import casadi as ca
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from ltdmodel.components.brakes.pneumatic.distributor_valve import (
    ACCELERATED_RELEASE_PARAMETERS,
    VALVE_PARAMETERS,
)
from ltdmodel.components.brakes.pneumatic.system import CELLS_PER_VEHICLE
from ltdmodel.components.brakes.pneumatic.wagon_brake import WagonAirBrake
from ltdmodel.components.data import catalogue as cat
from ltdmodel.components.train.brake_commands import BrakeCommand
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.components.train.train import Train

import ltdmodel as ltd
from ltdmodel.errors import ModelError
from ltdmodel.modelling.component import value_of
from ltdmodel.modelling.pneumatic import (
    GAMMA_AIR,
    P_ATM,
    R_AIR,
    T_AIR,
    PipeSegment,
    Supply,
    Volume,
)
from ltdmodel.modelling.smooth import softplus
from ltdmodel.modelling.translational import Fixed

PIPE = 6e5  # Pa, gauge: the catalogue's charged pipe
CHARGED = P_ATM + PIPE
TOL = {"reltol": 1e-6, "abstol": 1e-8}


def wagon_values(**over):
    """A wagon brake's keywords from the built-in catalogue (SI)."""
    data = dict(cat.brake_data().pneumatic)
    values = {k: data[k] for k in (*VALVE_PARAMETERS, *ACCELERATED_RELEASE_PARAMETERS)
              if k != "first_stage_pressure"}  # the C80's valve has the accelerated release
    values["first_stage_pressure"] = cat.brake_data().emergency_first_stage_pressure
    values.update(dead_volume=data["cylinder_dead_volume"], stroke=data["cylinder_stroke"],
                  spring_preload=data["cylinder_spring_preload"],
                  spring_rate=data["cylinder_spring_rate"], friction_k=0.322,
                  friction_a=150.0, friction_b=2.0, brake_scale=1.0, brake_speed_width=1e-3)
    values.update(aux_volume=data["aux_volume"], emergency_volume=data["emergency_volume"],
                  quick_service_volume=data["quick_service_volume"])
    values.update(over)
    return values


def wagon(name, p0=CHARGED, **over):
    return WagonAirBrake(name, brake=cat.builtin_catalogue().vehicle_type("C80").brake,
                         pipe_pressure=PIPE, p0=p0, **wagon_values(**over))


def one_wagon(pipe_of_t, p0=CHARGED):
    """One wagon brake on a prescribed pipe pressure p(t) (Pa, absolute)."""
    sim = ltd.System("sim")
    src = sim.add(Supply("src", pipe_of_t))
    w = sim.add(wagon("brk", p0))
    ground = sim.add(Fixed("ground"))
    sim.connect(src.port, w.pipe_port)
    sim.connect(w.flange, ground.flange)
    return ltd.compile(sim)


def ramp(t, t0, rate, size):
    """A smooth ramp of ``size`` Pa at ``rate`` Pa/s from t0 (corners of 100 Pa)."""
    return softplus(rate * (t - t0), 100.0) - softplus(rate * (t - t0) - size, 100.0)


def test_a_closed_brake_system_conserves_its_air():
    """Three wagons on a pipe charged 40 kPa below their reservoirs, every exit to the air
    shut (exhaust, quick-service bleed, vent): the valves apply and quick-serve, and the air
    in the pipe, reservoirs, chambers and cylinders stays what it was."""
    sim = ltd.System("sim")
    p_pipe = CHARGED - 40e3
    head = sim.add(Volume("head", 0.5e-3, p_pipe))
    ground = sim.add(Fixed("ground"))
    node = head.port
    for k in range(1, 4):
        seg = sim.add(PipeSegment(f"bp{k}", 12.0, 0.03246, cells=2, p0=p_pipe, V_b=1.5e-3))
        sim.connect(node, seg.port_a)
        node = seg.port_b
        w = sim.add(wagon(f"brk{k}", exhaust_choke=0.0, quick_service_bleed=0.0,
                          vent_valve=0.0))
        sim.connect(node, w.pipe_port)
        sim.connect(w.flange, ground.flange)
    model = ltd.compile(sim)
    t = np.linspace(0.0, 20.0, 201)
    # the isothermal masses are linear in the pressure states, so BDF keeps their sum to
    # its corrector's tolerance: 8e-8 at reltol 1e-6 (the valves apply at once at t = 0)
    res = ltd.simulate(model, t, reltol=1e-9, abstol=1e-11)
    qac = wagon_values()["qac_volume"]
    mass = res["head.mass"] + sum(
        res[f"bp{k}.mass"] + res[f"brk{k}.aux.mass"] + res[f"brk{k}.er.mass"]
        + res[f"brk{k}.qs.mass"] + res[f"brk{k}.cyl.mass"]
        + res[f"brk{k}.valve.p_qac"] * qac / (R_AIR * T_AIR) for k in range(1, 4))
    assert res["brk3.p"][-1] > 50e3  # it did apply
    assert np.max(np.abs(mass / mass[0] - 1)) < 1e-9


def test_the_distributor_valve_charges_applies_laps_releases_and_goes_to_emergency():
    """One wagon: reservoirs at 500 kPa on a 600 kPa pipe (charge); a 100 kPa reduction at
    20 kPa/s from 100 s (service, then lap); back to 600 kPa at 150 s (release); vented at
    1 MPa/s from 250 s (emergency)."""
    def pipe(t):
        return (CHARGED - ramp(t, 100.0, 20e3, 100e3) + ramp(t, 150.0, 20e3, 100e3)
                - ramp(t, 250.0, 1e6, PIPE - 5e3))

    model = one_wagon(pipe, p0=P_ATM + 5e5)
    t = np.linspace(0.0, 300.0, 3001)
    res = ltd.simulate(model, t, reltol=1e-5, abstol=1e-7)

    def at(name, when):
        return float(np.interp(when, t, res[name]))

    # charge: the reservoir fills from the pipe, the valve stays in release, no brake
    aux = res["brk.aux_gauge"][t <= 99]
    assert np.all(np.diff(aux) > -5.0) and 590e3 < aux[-1] < 600.1e3
    assert at("brk.valve.x", 99) > 0.99 and res["brk.p"][t <= 99].max() < 1e3
    # service: the main piston moves, the cylinder fills from the reservoir (the p V
    # balance of the air the reservoir gave: the cylinder at full travel from p_atm in its
    # dead volume), then laps and holds while the pipe holds
    assert at("brk.valve.x", 120) < 0.01
    v = wagon_values()
    brake = cat.builtin_catalogue().vehicle_type("C80").brake
    V_cyl = v["dead_volume"] + brake.cylinders * brake.cylinder_area * v["stroke"]
    given = (at("brk.aux_gauge", 99) - at("brk.aux_gauge", 140)) * v["aux_volume"]
    assert at("brk.p", 140) == pytest.approx(
        (given + P_ATM * v["dead_volume"]) / V_cyl - P_ATM, abs=1e3)
    assert abs(at("brk.p", 148) - at("brk.p", 130)) < 2e3
    assert at("brk.aux_gauge", 140) - at("brk.pipe", 140) < 2e3  # lapped at the pipe
    # release: the piston returns, the cylinder exhausts, the reservoir recharges
    assert at("brk.valve.x", 170) > 0.99
    assert at("brk.p", 240) < 5e3 and at("brk.aux_gauge", 240) > at("brk.aux_gauge", 160)
    assert res["brk.valve.e"][t < 250].max() < 1e-3  # no emergency in service
    # emergency: the quick-action chamber trips the emergency piston, the vent opens, the
    # emergency reservoir adds to the cylinder beyond service (brake.toml: 450 kPa)
    assert at("brk.valve.e", 252) > 0.99 and at("brk.valve.vent_flow", 251) > 0
    assert 430e3 < at("brk.p", 299) < 470e3


def test_full_service_equalises_reservoir_and_cylinder_on_the_pv_balance():
    """A 200 kPa reduction (beyond full service): the auxiliary reservoir and the cylinder
    equalise at (p_aux V_aux + p_atm V_dead) / (V_aux + V_cyl), V_cyl at full travel."""
    model = one_wagon(lambda t: CHARGED - ramp(t, 1.0, 20e3, 200e3))
    t = np.linspace(0.0, 120.0, 121)
    res = ltd.simulate(model, t, **TOL)
    v = wagon_values()
    brake = cat.builtin_catalogue().vehicle_type("C80").brake
    V_cyl = v["dead_volume"] + brake.cylinders * brake.cylinder_area * v["stroke"]
    p_eq = (CHARGED * v["aux_volume"] + P_ATM * v["dead_volume"]) / (v["aux_volume"] + V_cyl)
    assert res["brk.cyl.travel"][-1] == pytest.approx(v["stroke"], rel=1e-6)
    assert res["brk.p"][-1] == pytest.approx(p_eq - P_ATM, abs=300.0)
    assert res["brk.aux_gauge"][-1] == pytest.approx(p_eq - P_ATM, abs=300.0)
    # the catalogue's reservoir gives the [cylinder] table's full service: 2.5 x 170 kPa
    assert p_eq - P_ATM == pytest.approx(428.6e3, abs=1e3)


def small_train(n, commands, brake="pneumatic", **kw):
    return Train("t", ["HXD1"] + ["C80"] * n, brake=brake, brake_commands=commands, v0=20.0,
                 **kw)


def newton_pattern(model):
    """The structural pattern of IDAS's Newton matrix d res / d [x; z] (+ the identity)."""
    X = ca.vertcat(model.x, model.z)
    S = ca.jacobian(ca.vertcat(model.ode, model.alg), X).sparsity() + ca.Sparsity.diag(
        X.numel())
    r, c = S.get_triplet()
    return sp.csc_matrix((np.ones(len(r)), (r, c)), shape=S.shape)


# the first two pipe segments' states per law and cells per vehicle (1, the default, or 2):
# the head's segment is closed at its port_a (no flow path into its first cell), the next
# one's first flow path comes from the head's node; the heat-transfer default adds each
# cell's density (its temperature's state) and reads its neighbours' temperatures, so its
# rows are wider
_HEAD_POLY_1 = ["bp1.p1", "bp2.m_flow1", "bp2.p1"]
_HEAD_POLY_2 = ["bp1.m_flow2", "bp1.p1", "bp1.p2", "bp2.m_flow1", "bp2.m_flow2", "bp2.p1",
                "bp2.p2"]
LAW_STATES = {("polytropic", 1): (_HEAD_POLY_1, 10),
              ("heat-transfer", 1): (_HEAD_POLY_1 + ["bp1.rho1", "bp2.rho1"], 15),
              ("polytropic", 2): (_HEAD_POLY_2, 10),
              ("heat-transfer", 2): (_HEAD_POLY_2 + ["bp1.rho1", "bp1.rho2", "bp2.rho1",
                                                     "bp2.rho2"], 15)}


@pytest.mark.parametrize("n_wagons, law, cells", [
    (4, "polytropic", None), (24, "polytropic", None), (4, "heat-transfer", None),
    (24, "heat-transfer", None), (4, "polytropic", 2), (24, "heat-transfer", 2)])
def test_the_pneumatic_train_is_banded_without_algebraic_unknowns_or_a_head_volume(n_wagons,
                                                                                    law, cells):
    """What keeps the pneumatic brake's cost per IDAS step near the calibrated brake's
    (docs/architecture.md section 5, "Speed"): every pipe node's pressure and every flow
    balance explicit, each vehicle's units beside it (no dense row or column, LU in the
    natural order, csparse's, fills less than twice), and the head's dead end inside the first
    cell rather than a small volume of its own ringing against it; with the default cells
    per vehicle (CELLS_PER_VEHICLE, 1) and with 2."""
    model = ltd.compile(small_train(n_wagons, [BrakeCommand(1.0, "emergency")],
                                    pipe_thermal=law, cells_per_vehicle=cells))
    assert model.nz == 0
    names = list(model.state_names)
    states, band = LAW_STATES[(law, cells or CELLS_PER_VEHICLE)]
    assert sorted(n for n in names if n.startswith(("bp1.", "bp2."))) == sorted(states)
    A = newton_pattern(model)
    per_col, per_row = np.diff(A.indptr), np.diff(A.tocsr().indptr)
    assert per_col.max() <= band and per_row.max() <= band, (per_col.max(), per_row.max())
    A.data = np.random.default_rng(0).uniform(-1.0, 1.0, A.nnz)
    A = sp.csc_matrix(A + 20.0 * sp.identity(A.shape[0]))
    lu = sla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0)
    # each wagon's brake laid out before its pipe node (system.py): 1.5x on 210 wagons; the
    # order body, pipe, brake, coupling filled 3.0x
    assert lu.L.nnz + lu.U.nnz < 2.0 * A.nnz, (lu.L.nnz + lu.U.nnz, A.nnz)


@pytest.mark.slow
def test_an_emergency_wave_runs_along_the_train_in_order_below_the_speed_of_sound():
    tr = small_train(12, [BrakeCommand(1.0, "emergency")])
    res = tr.simulate(12.0, dt=0.002)
    keys = brake_timing(tr, res)
    drop = np.array(keys["pipe_drop_time_s"])
    assert keys["brake_model"] == "pneumatic" and drop.size == 12
    assert np.all(np.diff(drop) > 0)
    x = np.array(tr.offsets[1:])
    speed = np.polyfit(drop, x, 1)[0]
    # the default heat-transfer pipe lies between the isothermal and the adiabatic gas:
    # Laplace's c = 343 m/s bounds it
    assert 150.0 < speed < np.sqrt(GAMMA_AIR * R_AIR * T_AIR)
    cyl = np.array(keys["cylinder_half_time_s"])
    assert np.all(np.diff(cyl) > 0)  # the cylinders fill in the order the wave reached them


def test_the_brake_timing_keys_of_both_brake_models():
    cmds = [BrakeCommand(2.0, "service", 100e3)]
    for brake in ("calibrated", "pneumatic"):
        tr = small_train(3, cmds, brake=brake)
        res = tr.simulate(25.0, dt=0.01)
        keys = brake_timing(tr, res)
        assert keys["brake_model"] == brake
        drop, half = keys["pipe_drop_time_s"], keys["cylinder_half_time_s"]
        assert len(drop) == len(half) == 3
        assert all(d is not None and 0 < d < 5.0 for d in drop)
        # a cylinder reaches half its pressure after its pipe has dropped
        assert all(h is not None and h > d for h, d in zip(half, drop))


def test_no_brake_command_gives_null_keys():
    tr = small_train(2, [BrakeCommand(50.0, "service", 100e3)])
    res = tr.simulate(5.0, dt=0.1)
    keys = brake_timing(tr, res)
    assert keys["pipe_drop_time_s"] == [None, None]
    assert keys["cylinder_half_time_s"] == [None, None]


def test_a_heat_transfer_pipe_carries_its_temperature_along_the_train():
    """pipe_thermal="heat-transfer": every segment has its gas temperatures, the joints
    carry them (pipe.join), and the emergency's fast expansion cools the gas along the train
    by more than 10 K below its wall (an isothermal pipe would stay at 293.15 K)."""
    tr = Train("t", ["HXD1", "C80", "C80", "C80"], brake="pneumatic", v0=10.0,
               pipe_thermal="heat-transfer", brake_commands=[BrakeCommand(0.5, "emergency")])
    assert {s.thermal for s in tr.pneumatic.segments} == {"heat-transfer"}
    res = tr.simulate(3.0, dt=0.01)
    for k in (1, 4):  # each segment's last cell, at its valve's node
        assert 200.0 < res[f"bp{k}.T_gas{CELLS_PER_VEHICLE}"].min() < 283.15
    assert res["brk4.p"][-1] > 100e3  # the wave applied the tail's brake in emergency


def test_the_single_application_runs_as_a_service_command():
    tr = Train("t", ["HXD1", "C80", "C80"], brake="pneumatic", v0=20.0,
               params={"t_brake": 1.0, "reduction": 100e3})
    res = tr.simulate(30.0, dt=0.1)
    assert res["brk3.p"][-1] > 150e3  # applied (p V balance of 100 kPa: ~210 kPa)
    assert res["brk3.p"][-1] == pytest.approx(res["brk2.p"][-1], rel=0.02)
    assert res["abv1.eq_gauge"][-1] == pytest.approx(PIPE - 100e3, abs=2e3)


# ---- errors ----------------------------------------------------------------------------------

def test_bad_brake_model_and_options_are_errors():
    with pytest.raises(ModelError, match=r"^Train 't': brake must be one of calibrated, "
                                         r"pneumatic, got 'air'$"):
        Train("t", ["HXD1", "C80"], brake="air")
    with pytest.raises(ModelError, match=r"^Train 't': cells_per_vehicle is an option of "
                                         r"brake='pneumatic'$"):
        Train("t", ["HXD1", "C80"], cells_per_vehicle=2)
    with pytest.raises(ModelError, match=r"^Train 't': cells_per_vehicle must be a whole "
                                         r"number >= 1, got 0$"):
        Train("t", ["HXD1", "C80"], brake="pneumatic", cells_per_vehicle=0)
    with pytest.raises(ModelError, match=r"^Train 't': pipe_thermal is an option of "
                                         r"brake='pneumatic'$"):
        Train("t", ["HXD1", "C80"], pipe_thermal="heat-transfer")
    with pytest.raises(ModelError, match=r"^Train 't': pipe_thermal must be one of isothermal, "
                                         r"polytropic, heat-transfer, got 'adiabatic'$"):
        Train("t", ["HXD1", "C80"], brake="pneumatic", pipe_thermal="adiabatic")
    with pytest.raises(ModelError, match=r"^Train 't': brake='pneumatic' needs a locomotive"):
        Train("t", ["C80", "C80"], brake="pneumatic")
    with pytest.raises(ModelError, match=r"^Train 't': loco_brake=True needs brake_commands$"):
        Train("t", ["HXD1", "C80"], brake="pneumatic", loco_brake=True)


def test_parameters_of_the_other_brake_model_are_errors():
    with pytest.raises(ModelError, match=r"^Train 't': parameter 'wave_speed' has no effect: "
                                         r"the train's brake is pneumatic"):
        Train("t", ["HXD1", "C80"], brake="pneumatic", params={"wave_speed": 250.0})
    with pytest.raises(ModelError, match=r"^Train 't': parameter 'pipe_diameter' has no "
                                         r"effect: the train's brake is the calibrated one"):
        Train("t", ["HXD1", "C80"], params={"pipe_diameter": 0.03})


def test_the_pipes_polytropic_exponent_is_an_error_where_no_law_reads_it(tmp_path):
    """The exponent is read only by pipe_thermal="polytropic": given to another law (the
    default heat-transfer one) it would change nothing, so it is refused, by params= and
    from a catalogue whose value is not the isothermal 1."""
    with pytest.raises(ModelError, match=r"^Train 't': parameter 'pipe_polytropic_exponent' "
                                         r"has no effect: the train's brake pipe is not "
                                         r"polytropic \(brake='pneumatic' with "
                                         r"pipe_thermal='polytropic'"):
        Train("t", ["HXD1", "C80"], brake="pneumatic",
              params={"pipe_polytropic_exponent": 1.4})
    from importlib import resources

    text = (resources.files("ltdmodel.components.data") / "catalogue" / "brake.toml").read_text()
    assert "pipe_polytropic_exponent = 1.0 " in text
    (tmp_path / "brake.toml").write_text(text.replace("pipe_polytropic_exponent = 1.0 ",
                                                      "pipe_polytropic_exponent = 1.4 "))
    adiabatic = cat.load_catalogue(tmp_path)
    with pytest.raises(ModelError, match=r"^Train 't': the catalogue's pipe_polytropic_exponent "
                                         r"1.4 has no effect with pipe_thermal='heat-transfer': "
                                         r"build the train with pipe_thermal='polytropic' to use "
                                         r"it, or leave it at 1$"):
        Train("t", ["HXD1", "C80"], brake="pneumatic", catalogue=adiabatic)
    polytropic = Train("t", ["HXD1", "C80"], brake="pneumatic", catalogue=adiabatic,
                       pipe_thermal="polytropic")
    assert value_of(polytropic.P["pipe_polytropic_exponent"]) == 1.4


def test_a_negative_pneumatic_parameter_is_an_error():
    with pytest.raises(ModelError, match=r"pipe_diameter"):
        Train("t", ["HXD1", "C80"], brake="pneumatic", params={"pipe_diameter": -0.03})


def test_bad_pneumatic_catalogue_data_is_an_error_naming_the_field(tmp_path):
    from importlib import resources

    text = (resources.files("ltdmodel.components.data") / "catalogue" / "brake.toml").read_text()
    bad = text.replace("vent_valve_mm = 16.0", "vent_valve_mm = -16.0")
    (tmp_path / "brake.toml").write_text(bad)
    with pytest.raises(ModelError, match=r"^brake.toml, \[pneumatic\]: vent_valve_mm must be > 0, "
                                         r"not -16$"):
        cat.load_catalogue(tmp_path)
    missing = text.replace("vent_valve_mm = 16.0", "")
    (tmp_path / "brake.toml").write_text(missing)
    with pytest.raises(ModelError, match=r"^brake.toml, \[pneumatic\]: vent_valve_mm is missing$"):
        cat.load_catalogue(tmp_path)
    (tmp_path / "brake.toml").write_text(text.replace("vent_valve_mm = 16.0",
                                                      "vent_valve_mm = 16.0\nvent_mm = 3.0"))
    with pytest.raises(ModelError, match=r"^brake.toml, \[pneumatic\]: vent_mm is not a known "
                                         r"field$"):
        cat.load_catalogue(tmp_path)


# ---- the command line ------------------------------------------------------------------------

@pytest.mark.slow
def test_the_brake_option_of_the_studies_and_of_simulate(tmp_path, capsys):
    import json

    from ltdmodel.cli.ltd import main

    assert main(["run", "full-braking", "--wagons", "2", "--brake", "pneumatic", "--json",
                 "--no-plots"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["brake_model"] == "pneumatic" and len(out["pipe_drop_time_s"]) == 2
    path = tmp_path / "two.toml"
    path.write_text('name = "two"\ninitial_speed_kmh = 30.0\n\n[brake]\nreduction_kPa = 80.0\n'
                    'wave_speed_m_per_s = 250.0\n\n[[vehicles]]\ntype = "HXD1"\n\n'
                    '[[vehicles]]\ntype = "C80"\ncount = 2\n')
    assert main(["simulate", str(path), "--t-end", "10", "--brake", "pneumatic", "--json",
                 "--no-plots"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["brake_model"] == "pneumatic" and len(out["cylinder_half_time_s"]) == 2
    assert ("warning: brake: the pneumatic brake leaves out the consist's calibrated-brake "
            "parameters wave_speed") in captured.err
    assert main(["run", "full-braking", "--brake", "air"]) == 2
    assert ("ltd run full-braking: error: argument --brake: invalid choice: 'air' (choose "
            "from 'calibrated', 'pneumatic')") in capsys.readouterr().err


def test_the_validation_table_is_the_committed_json():
    """docs/validation.md's pneumatic-brake table is generated from
    docs/results/pneumatic_brake.json (benchmarks/plot_pneumatic.py --write-docs)."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("plot_pneumatic",
                                                  root / "benchmarks" / "plot_pneumatic.py")
    plot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(plot)
    text = (root / "docs" / "validation.md").read_text()
    table = text.split("<!-- pneumatic_brake:begin (generated: plot_pneumatic.py "
                       "--write-docs) -->\n")[1].split("\n<!-- pneumatic_brake:end -->")[0]
    assert table == plot.tables(root)


@pytest.mark.slow
def test_the_largest_force_is_differentiable_in_the_pipe_diameter():
    """Exact sensitivities through IDAS accept the pneumatic parameters: d(smooth max of the
    coupler forces)/d(pipe_diameter) against central differences, the model not rebuilt."""
    from ltdmodel.solvers.sensitivity import SmoothMax, sensitivities

    tr = small_train(3, [BrakeCommand(1.0, "service", 100e3)])
    model = ltd.compile(tr)
    t = np.linspace(0.0, 12.0, 241)
    forces = tr.coupling_force_names()
    out = SmoothMax(forces, 20.0, absolute=True, scale=1e5, reference=0.0)
    tol = {"reltol": 1e-8, "abstol": 1e-10}
    S = sensitivities(model, t, [out], ["pipe_diameter"], **tol)
    # h: the integration's noise (reltol 1e-8 of the value, ~9,400) over 2 h is 2e-4 of the
    # slope at h = 1e-3 D, 2e-3 at 1e-4 D; the truncation at 1e-3 D is 5e-7 (reltol 1e-10)
    D, h = 0.03246, 1e-3 * 0.03246
    up, down = (sensitivities(model, t, [out], ["pipe_diameter"],
                              values={"pipe_diameter": D + s * h}, **tol).values[0]
                for s in (1, -1))
    assert S.jacobian[0][0] == pytest.approx((up - down) / (2 * h), rel=1e-3)
    assert S.jacobian[0][0] != 0.0


def test_a_brake_file_without_pneumatic_data_cannot_build_the_pneumatic_brake(tmp_path):
    from importlib import resources

    text = (resources.files("ltdmodel.components.data") / "catalogue" / "brake.toml").read_text()
    (tmp_path / "brake.toml").write_text(text.split("[pneumatic]")[0])
    catalogue = cat.load_catalogue(tmp_path)
    assert catalogue.brake.pneumatic is None
    Train("t", ["HXD1", "C80"], catalogue=catalogue)  # the calibrated brake needs none
    with pytest.raises(ModelError, match=r"^Train 't': brake='pneumatic' needs the brake "
                                         r"data's \[pneumatic\] table \(brake.toml\); this "
                                         r"catalogue's has none$"):
        Train("t", ["HXD1", "C80"], catalogue=catalogue, brake="pneumatic")


def test_the_sensitivities_of_a_pneumatic_train_are_forward_by_default():
    """More parameters than outputs would take the adjoint, but CasADi's IDAS interface
    does not pass the pneumatic train's BDF order limit (its solver defaults) to the
    backward run: "auto" takes the forward method; an adjoint asked for says why it may be
    slow and runs at IDAS's orders up to 5 (forward at order 2 under the adjoint, the
    process crashed: a segmentation fault), its derivatives the forward method's; the
    calibrated train keeps the adjoint."""
    from ltdmodel.solvers.sensitivity import SmoothMax, backward_order_limited, sensitivities

    tr = small_train(2, [BrakeCommand(0.5, "service", 100e3)])
    model = ltd.compile(tr)
    assert backward_order_limited(model) == 2
    t = np.linspace(0.0, 2.0, 41)
    out = SmoothMax(tr.coupling_force_names(), 20.0, absolute=True, scale=1e5, reference=0.0)
    params = ["pipe_diameter", "aux_volume"]
    S = sensitivities(model, t, [out], params)
    assert S.method == "forward"
    with pytest.warns(RuntimeWarning, match=r"integrates at BDF order <= 2 \(its solver "
                                            r"defaults\), which CasADi's IDAS interface"):
        A = sensitivities(model, t, [out], params, method="adjoint")  # crashed at order 2
    assert A.method == "adjoint"
    assert A.jacobian == pytest.approx(S.jacobian, rel=1e-3)
    with pytest.raises(ModelError, match=r"^sensitivities\(\): method='adjoint' with "
                                         r"max_multistep_order=2: CasADi's adjoint"), \
            pytest.warns(RuntimeWarning):
        sensitivities(model, t, [out], params, method="adjoint", max_multistep_order=2)
    calibrated = ltd.compile(Train("c", ["HXD1", "C80", "C80"], params={"t_brake": 0.5}))
    assert backward_order_limited(calibrated) is None
