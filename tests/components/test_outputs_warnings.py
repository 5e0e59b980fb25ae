"""Nothing computed is lost, and no silent outcome (issue 25): ``ltd simulate`` keeps the
summary, the JSON and the CSV when a figure fails, draws every figure under every kind of
brake command, reports a force extreme that does not exist as such, and every run warning
(components.train.outputs) fires exactly when its condition holds."""

import csv
import json

import numpy as np
import pytest
from ltdmodel.components.data.catalogue import load_catalogue
from ltdmodel.components.train import run as run_mod
from ltdmodel.components.train.brake_commands import BrakeCommand as C
from ltdmodel.components.train.outputs import (
    RECHARGE_MARGIN,
    coupler_warnings,
    series,
)
from ltdmodel.components.train.run import pipe_pressure_names, plots, summarise
from ltdmodel.components.train.schedule import Command
from ltdmodel.components.train.spec import VehicleSpec
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track

from ltdmodel.cli import ltd as ltd_cli
from ltdmodel.cli.ltd import main
from ltdmodel.errors import ModelError
from ltdmodel.solvers.sweep import SweepResult

FIGURES = {"force_envelope.png", "force_heatmap.png", "speed.png", "pressures.png",
           "energy.png"}
SMALL = ["HXD1", "C80", "C80", "C80", "TAIL"]

BRAKED = """
name = "braked"
gear = "lookup"
initial_speed_kmh = 40.0

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 3

[tail]
type = "TAIL"

[[brake.commands]]
time_s = 0.5
kind = "service"
reduction_kPa = 60.0

[[brake.commands]]
time_s = 4.0
kind = "release"

[[brake.commands]]
time_s = 6.0
kind = "emergency"
"""


@pytest.fixture
def braked(tmp_path):
    path = tmp_path / "braked.toml"
    path.write_text(BRAKED)
    return path


def simulate_json(args, capsys):
    assert main(["simulate", *args, "--json"]) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err


def figure_names(summary):
    return {p.rsplit("/", 1)[-1] for p in summary["figures"]}


# ---- A. every figure under every kind of brake command; a failing figure is a warning --


def test_every_figure_is_drawn_with_service_release_and_emergency_commands(braked, capsys):
    """The issue's lost run: [[brake.commands]] made the pressure figure ask for
    brk2.reduction, which a control valve does not have."""
    out, csv_path = braked.parent / "figs", braked.parent / "run.csv"
    r, err = simulate_json([str(braked), "--t-end", "8", "--out", str(out), "--csv",
                            str(csv_path)], capsys)
    assert figure_names(r) == FIGURES and not any(w.startswith("figure:")
                                                  for w in r["warnings"])
    assert all((out / n).stat().st_size > 10_000 for n in FIGURES)
    assert json.loads((out / "summary.json").read_text()) == r
    assert "brk2.p [Pa]" in csv_path.read_text().splitlines()[0]


def test_the_pressure_figure_reads_each_brakes_own_pipe_quantity(tmp_path):
    """A control valve (brake commands) has the local pipe pressure (brk.pipe), a single
    application cylinder the reduction; both give the pipe pressure: charged (600 kPa)
    at the start, and vented to near 0 after an emergency at 6 s.  The independent brake
    (loco_brake=True; no consist key switches it on yet, so built in Python) adds the
    locomotive's cylinder, and every figure is drawn."""
    tr = Train.from_types(SMALL, gear="lookup", v0=40 / 3.6, loco_brake=True,
                          brake_commands=[C(0.5, "service", 60e3),
                                          C(1.0, "independent", pressure=300e3),
                                          C(4.0, "release"), C(6.0, "emergency")])
    res = tr.simulate(8.0, dt=0.05)
    names, to_pressure = pipe_pressure_names(tr, tr.brakes)
    assert names == ["brk2.pipe", "brk3.pipe", "brk4.pipe"]
    p = to_pressure(series(res, names))
    assert p[:, 0] == pytest.approx(600e3, abs=100.0)
    assert p[:, -1].max() < 50e3  # vented by the emergency
    assert res["lbrk1.p"].max() > 100e3  # the independent brake applied
    summary = summarise(tr, res)
    figs = plots(tr, res, summary, tmp_path)
    assert {f.rsplit("/", 1)[-1] for f in figs} == FIGURES
    assert not any(w.startswith("figure:") for w in summary["warnings"])

    single = Train.from_types(SMALL, gear="lookup", v0=40 / 3.6,
                              params={"t_brake": 0.5, "reduction": 100e3})
    res1 = single.simulate(8.0, dt=0.05)
    names, to_pressure = pipe_pressure_names(single, single.brakes)
    assert names == ["brk2.reduction", "brk3.reduction", "brk4.reduction"]
    p = to_pressure(series(res1, names))
    assert p[:, 0] == pytest.approx(600e3, abs=100.0)
    assert p[:, -1] == pytest.approx(500e3, rel=0.01)  # 600 - 100 kPa


def test_a_failing_figure_is_a_warning_and_nothing_computed_is_lost(braked, capsys,
                                                                    monkeypatch):
    out, csv_path = braked.parent / "figs", braked.parent / "run.csv"
    seen = {}
    envelope = run_mod._envelope

    def first_figure(plt, train, res, summary):
        # the CSV and the summary exist before the first figure is drawn
        seen["csv"], seen["summary"] = csv_path.is_file(), (out / "summary.json").is_file()
        return envelope(plt, train, res, summary)

    def broken(plt, train, res):
        plt.subplots()  # a figure half drawn, then the failure
        raise RuntimeError("no display")

    monkeypatch.setattr(run_mod, "_envelope", first_figure)
    monkeypatch.setattr(run_mod, "_speeds", broken)
    # one process: files first, then figures (with a core idle a forked child draws them
    # meanwhile instead: tests/cli/test_simulate_overlap.py)
    monkeypatch.setattr(ltd_cli, "default_workers", lambda: 1)
    monkeypatch.setattr(run_mod, "default_workers", lambda: 1)
    r, err = simulate_json([str(braked), "--t-end", "8", "--out", str(out), "--csv",
                            str(csv_path)], capsys)
    message = "figure: speed.png (speeds) was not drawn: RuntimeError: no display"
    assert seen == {"csv": True, "summary": True}
    assert message in r["warnings"] and f"warning: {message}" in err.splitlines()
    assert figure_names(r) == FIGURES - {"speed.png"} and not (out / "speed.png").exists()
    assert json.loads((out / "summary.json").read_text()) == r
    with open(csv_path) as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == 1 + 161 and rows[0][0] == "t [s]"

    import matplotlib.pyplot as plt

    assert plt.get_fignums() == []  # the half-drawn figure was closed
    # the text report: printed before the figures, the failure on stderr
    assert main(["simulate", str(braked), "--t-end", "8", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("braked: 1 locomotive(s) + 3 wagons + tail device")
    assert f"warning: {message}" in captured.err.splitlines()
    assert "figure: " + str(out / "pressures.png") in captured.out.splitlines()


def test_a_csv_that_cannot_be_written_is_a_warning(braked, capsys):
    missing = braked.parent / "no-such-folder" / "run.csv"
    r, err = simulate_json([str(braked), "--t-end", "8", "--no-plots", "--csv",
                            str(missing)], capsys)
    message = (f"csv: {missing} was not written: [Errno 2] No such file or directory: "
               f"'{missing}'")
    assert message in r["warnings"] and f"warning: {message}" in err.splitlines()
    assert "csv" not in r and r["max_draft_kN"] > 0


# ---- B. a force extreme that does not exist ------------------------------------------------

AT_REST = """
name = "pull"
gear = "lookup"
initial_speed_kmh = 0.0
start = "equilibrium"

[driving]
initial_effort = 0.5

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 3
"""


def test_a_run_without_buff_or_without_draft_reports_none(tmp_path, capsys):
    """Pulled away from rest in equilibrium, every coupling stays in draft: no buff at
    all; braked by the dynamic brake from 60 km/h, every coupling stays in buff."""
    (tmp_path / "pull.toml").write_text(AT_REST)
    (tmp_path / "brake.toml").write_text(AT_REST.replace("initial_speed_kmh = 0.0",
                                                         "initial_speed_kmh = 60.0")
                                         .replace("initial_effort = 0.5",
                                                  "initial_effort = -0.5"))
    for name, none, some in (("pull", "buff", "draft"), ("brake", "draft", "buff")):
        path = str(tmp_path / f"{name}.toml")
        r, _ = simulate_json([path, "--t-end", "3", "--no-plots"], capsys)
        for key in ("kN", "coupling", "time_s", "position_m"):
            assert r[f"max_{none}_{key}"] is None, (name, key)
        assert r[f"max_{some}_kN"] > 50.0 and r[f"max_{some}_coupling"] == 1
        assert r[f"envelope_{none}_kN"] == [0.0, 0.0, 0.0]
        assert main(["simulate", path, "--t-end", "3", "--no-plots"]) == 0
        lines = capsys.readouterr().out.splitlines()
        sense = {"buff": "compression", "draft": "tension"}[none]
        assert f"max {none:5s}     none: no coupling was in {none} ({sense}) during the run" \
            in lines
    # a sweep over such rows still has a worst case
    rows = [{"status": "ok", "scenario": 0, "max_buff_kN": None},
            {"status": "ok", "scenario": 1, "max_buff_kN": 3.0}]
    result = SweepResult(rows, metric="max_buff_kN")
    assert result.summary()["worst"] == 3.0 and result.summary()["worst_scenario"] == 1
    assert result.values().tolist() == [3.0]


# ---- C. commands that never take effect ---------------------------------------------------


def test_commands_that_never_take_effect_are_warned():
    tr = Train.from_types(SMALL, gear="lookup", v0=30 / 3.6,
                          schedule=[Command(time=1.0, effort=0.5),
                                    Command(time=5.0, effort=0.2),
                                    Command(position=2.0, effort=0.3),
                                    Command(position=500.0, effort=0.0)],
                          brake_commands=[C(1.0, "service", 50e3),
                                          C(None, "release", position=1000.0),
                                          C(10.0, "emergency")])
    res = tr.simulate(3.0)
    got = res["s_head"].max()
    end = "the end of the run (t = 3 s)"
    expected = [
        f"schedule: command 2 'effort 0.2 at t = 5 s' did not take effect: t = 5 s is not "
        f"before {end}",
        f"schedule: command 4 'effort 0 at 500 m' did not take effect: the head never "
        f"reached 500 m before {end} (it got to {got:.0f} m)",
        f"brake: command 2 ('release' at 1000 m) did not take effect: the head never "
        f"reached 1000 m before {end} (it got to {got:.0f} m)",
        f"brake: command 3 ('emergency' at t = 10 s) did not take effect: it is not before "
        f"{end}"]
    warnings = [w for w in summarise(tr, res)["warnings"]
                if w.startswith(("schedule:", "brake: command"))]
    assert warnings == expected
    # the same commands moved into the run by their parameters: no warning
    res = tr.simulate(3.0, params={"effort_t2": 2.0, "effort_x4": 10.0, "brake_x2": 20.0,
                                   "brake_t3": 2.5})
    assert [w for w in summarise(tr, res)["warnings"]
            if w.startswith(("schedule:", "brake: command"))] == []


def test_a_remote_groups_command_counts_its_radio_lag():
    tr = Train.from_types(["HXD1", "C80", "C80", VehicleSpec("HXD1", "remote")], gear="lookup",
                          v0=30 / 3.6, schedule=[Command(time=2.0, effort=0.5,
                                                         group="remote1")])
    res = tr.simulate(3.0)
    assert summarise(tr, res)["warnings"] == [
        "schedule: command 1 'effort 0.5 at t = 2 s' for group 'remote1' did not take "
        "effect: t = 2 s + 3.5 s radio lag of 'remote1' is not before the end of the run "
        "(t = 3 s)"]
    res = tr.simulate(3.0, params={"slave_lag": 0.5})
    assert summarise(tr, res)["warnings"] == []


# ---- D. the run warnings, each where it must fire and where it must not -------------------


def test_leaving_a_level_route_is_warned():
    """The route warning fires on a level tangent route too (it was skipped there); a
    route of single points (no route given) has no ends to leave."""
    level = Track(distance=[0.0, 400.0], gradient=[0.0, 0.0])
    assert level.level_tangent and level.extent() == (0.0, 400.0)
    assert Track().extent() is None
    tr = Train.from_types(SMALL, gear="lookup", v0=30 / 3.6, track=level, s0=390.0)
    res = tr.simulate(3.0)
    t_out = res.t[np.argmax(res["s_head"] > 400.0)]
    assert summarise(tr, res)["warnings"] == [
        f"route: the head ran past the end of the route (400 m) at t = {t_out:.1f} s; "
        "beyond it the last gradient and curvature continue"]
    behind = Train.from_types(SMALL, gear="lookup", v0=30 / 3.6, track=level, s0=50.0)
    assert summarise(behind, behind.simulate(3.0))["warnings"] == [
        "route: the tail was before the start of the route (0 m) at t = 0.0 s; there the "
        "first gradient and curvature apply"]
    inside = Train.from_types(SMALL, gear="lookup", v0=30 / 3.6, track=level, s0=200.0)
    assert summarise(inside, inside.simulate(3.0))["warnings"] == []
    nowhere = Train.from_types(SMALL, gear="lookup", v0=30 / 3.6, s0=390.0)
    assert summarise(nowhere, nowhere.simulate(3.0))["warnings"] == []


def test_over_speed_is_warned_above_the_types_maximum_only():
    fast = Train.from_types(SMALL, gear="lookup", v0=101 / 3.6)
    assert summarise(fast, fast.simulate(1.0))["warnings"] == [
        "over-speed: 3 C80 vehicle(s) above their maximum speed 100 km/h, first vehicle 2 "
        "at t = 0.0 s; highest 101.0 km/h"]
    below = Train.from_types(SMALL, gear="lookup", v0=99 / 3.6)
    assert summarise(below, below.simulate(1.0))["warnings"] == []


def brake_run(commands, t_end):
    tr = Train.from_types(["HXD1", "C80", "C80", "TAIL"], gear="lookup", v0=80 / 3.6,
                          brake_commands=commands)
    res = tr.simulate(t_end, dt=0.5)
    return tr, res, summarise(tr, res)["warnings"]


def deficits(tr, res, time):
    i = int(np.searchsorted(res.t, time))
    D = [res[f"{b.name}.aux_deficit"][i] for b in tr.brakes]
    return tr.brakes[int(np.argmax(D))].name, max(D)


def test_an_application_before_the_reservoirs_recharged_is_warned():
    """10 s of release leave the reservoirs tens of kPa down (the recharge time constant
    is 30 s): a service at 15 s is warned, by time or by position; one at 99 s is not."""
    tr, res, warnings = brake_run([C(1.0, "service", 100e3), C(10.0, "release"),
                                   C(15.0, "service", 50e3)], 16.0)
    name, worst = deficits(tr, res, 15.0)
    assert worst > RECHARGE_MARGIN
    assert warnings == [f"brake: service at t = 15 s before the auxiliary reservoirs "
                        f"recharged: {name} is {worst / 1e3:.0f} kPa below the charged pipe, "
                        "so its cylinder pressure is lower"]
    x = float(np.interp(15.0, res.t, res["s_head"]))
    tr, res, warnings = brake_run([C(1.0, "service", 100e3), C(10.0, "release"),
                                   C(None, "service", 50e3, position=x)], 16.0)
    when = float(res.t[np.argmax(res["s_head"] >= x)])
    name, worst = deficits(tr, res, when)
    assert 15.0 <= when <= 15.5 and worst > RECHARGE_MARGIN
    assert warnings == [f"brake: service at t = {when:g} s before the auxiliary reservoirs "
                        f"recharged: {name} is {worst / 1e3:.0f} kPa below the charged pipe, "
                        "so its cylinder pressure is lower"]
    _, _, warnings = brake_run([C(1.0, "service", 100e3), C(10.0, "release"),
                                C(99.0, "service", 50e3)], 100.0)
    assert warnings == []


def test_a_run_ending_before_the_pipe_recharged_is_warned():
    tr, res, warnings = brake_run([C(1.0, "service", 100e3), C(10.0, "release")], 16.0)
    name, worst = deficits(tr, res, 16.0)
    assert warnings == [f"brake: the brake pipe did not recharge by the end of the run "
                        f"(t = 16 s): {name}'s auxiliary reservoir is {worst / 1e3:.0f} kPa "
                        "below the charged pipe"]
    _, _, warnings = brake_run([C(1.0, "service", 100e3), C(10.0, "release")], 100.0)
    assert warnings == []


def test_coupler_forces_beyond_the_solid_stop_or_the_rated_strength_are_warned():
    """Coupling 1 (HXD1-C80) goes solid above the QKX-100's 2150 kN at full travel,
    coupling 2 (C80-C80) above the MT-2's 2200 kN; the C80's type 16/17 coupler is rated
    3430 kN in draft (catalogue coupler_strength_kN)."""
    tr = Train.from_types(["HXD1", "C80", "C80"], gear="lookup")
    t = np.array([0.0, 1.0, 2.0])
    F = np.zeros((2, 3))
    F[0, 1], F[1, 2] = 2149e3, -2199e3  # just inside
    assert coupler_warnings(tr, t, F) == []
    F[0, 1], F[1, 2] = 2151e3, -2300e3
    assert coupler_warnings(tr, t, F) == [
        "coupler: 2 coupling(s) beyond the force at which a draft gear reaches full travel "
        "(its solid stop); largest: coupling 2, 2300 kN (buff) at t = 2.00 s, against "
        "2200 kN (MT-2 at full travel)"]
    F[0, 2] = 3500e3
    assert coupler_warnings(tr, t, F) == [
        "coupler: 2 coupling(s) beyond the force at which a draft gear reaches full travel "
        "(its solid stop); largest: coupling 1, 3500 kN (draft) at t = 2.00 s, against "
        "2150 kN (QKX-100 at full travel)",
        "coupler: 1 coupling(s) in draft beyond their couplers' rated strength; largest: "
        "coupling 1, 3500 kN at t = 2.00 s, against 3430 kN (the C80 coupler's static "
        "tensile failure load)"]
    F[0, 2] = -3500e3  # the rating is a tensile one: in buff only the solid stop counts
    assert len(coupler_warnings(tr, t, F)) == 1


WEAK = """
[WEAK]
kind = "wagon"
description = "a wagon with a weak coupler (test data)"
mass_t = 100.0
length_m = 12.0
axles = 4
draft_gear = "MT-2"
coupler_strength_kN = {strength}

[WEAK.resistance]
a_N_per_kN = 0.92
b_N_per_kN_per_kmh = 0.0048
c_N_per_kN_per_kmh2 = 0.000125
starting_N_per_kN = 5.0

[WEAK.brake]
cylinders = 1
cylinder_diameter_mm = 254.0
rigging_ratio = 7.7
rigging_efficiency = 0.9
shoes = 8
shoe_type = "high-friction composite"
"""


def test_a_catalogue_coupler_rating_reaches_the_run_warnings(tmp_path):
    """A user's wagon rated 100 kN, pulled from rest at 206 kN behind the locomotive."""
    (tmp_path / "vehicles.toml").write_text(WEAK.format(strength="100.0"))
    cat = load_catalogue(tmp_path)
    assert cat.vehicle_type("WEAK").coupler_strength == 100e3
    assert cat.vehicle_type("HXD1").coupler_strength is None
    tr = Train.from_types(["HXD1", "WEAK", "WEAK", "WEAK"], gear="lookup", catalogue=cat,
                          start="equilibrium", params={"effort0": 0.5})
    res = tr.simulate(1.0)
    F = series(res, tr.coupling_force_names())
    j, i = np.unravel_index(int(np.argmax(F)), F.shape)
    over = int((F.max(axis=1) > 100e3).sum())
    assert over == 2 and j == 0
    assert summarise(tr, res)["warnings"] == [
        f"coupler: {over} coupling(s) in draft beyond their couplers' rated strength; "
        f"largest: coupling 1, {F[j, i] / 1e3:.0f} kN at t = {res.t[i]:.2f} s, against "
        "100 kN (the WEAK coupler's static tensile failure load)"]
    (tmp_path / "vehicles.toml").write_text(WEAK.format(strength="0.0"))
    with pytest.raises(ModelError, match=r"vehicles.toml, \[WEAK\]: coupler_strength_kN must "
                                         r"be > 0, not 0$"):
        load_catalogue(tmp_path)


# ---- the figures' cost: matplotlib imported during the run, long lines binned -----------


def test_a_long_line_is_drawn_through_each_bins_extremes():
    """line_bins: every bin's smallest and largest value in time order, the first and the
    last point, so that a drawn line keeps every peak with ~2 points per bin."""
    t = np.linspace(0.0, 1100.0, 22001)
    y = np.sin(t / 7.0)
    y[12345], y[777] = 5.0, -4.0  # one-sample spikes
    tb, yb = run_mod.line_bins(t, y, columns=1000)
    assert tb.size <= 2 * 1000 + 2 and np.all(np.diff(tb) > 0)
    assert (tb[0], tb[-1]) == (t[0], t[-1]) and (yb.max(), yb.min()) == (5.0, -4.0)
    step = -(-t.size // 1000)
    for k in range(0, t.size - step, step):  # each bin's extremes are among the points
        inside = (tb >= t[k]) & (tb <= t[k + step - 1])
        assert yb[inside].max() == y[k:k + step].max()
        assert yb[inside].min() == y[k:k + step].min()
    short = np.linspace(0.0, 1.0, 50)
    assert run_mod.line_bins(short, short, columns=1000)[1] is short  # every time drawn


def test_matplotlib_is_imported_during_the_run_and_plots_waits_for_it(braked, tmp_path):
    """run_consist(figures=True) starts the import in a thread before the integration;
    plots() joins it and draws every figure."""
    run_mod._PRELOAD.clear()
    train, res, summary = run_mod.run_consist(braked, t_end=2.0, figures=True)
    assert len(run_mod._PRELOAD) == 1 and run_mod._PRELOAD[0].name == "ltd-import-matplotlib"
    figs = plots(train, res, summary, tmp_path)
    assert not run_mod._PRELOAD[0].is_alive()
    assert {f.rsplit("/", 1)[-1] for f in figs} == FIGURES


def test_a_figure_saved_from_one_draw_is_the_tight_one_within_a_few_pixels(tmp_path):
    """save_tight crops one draw on an enlarged canvas to the drawing plus FIGURE_PAD:
    the size of savefig(bbox_inches="tight")'s image within 3 pixels, the same drawing; a
    label outside the figure but within the margin is kept, one across the enlarged
    canvas's edge leaves the figure to savefig (False)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot([0, 1, 2], [3, -1, 2], label="a line")
    ax.set_xlabel("time (s)")
    ax.set_title("a title")
    ax.legend()
    fig.savefig(tmp_path / "tight.png", dpi=run_mod.FIGURE_DPI, bbox_inches="tight")
    assert run_mod.save_tight(fig, tmp_path / "once.png")
    tight, once = (np.asarray(Image.open(tmp_path / f).convert("L"), float)
                   for f in ("tight.png", "once.png"))
    assert all(abs(a - b) <= 3 for a, b in zip(tight.shape, once.shape))
    h, w = min(tight.shape[0], once.shape[0]), min(tight.shape[1], once.shape[1])
    assert 0.2 < (once < 128).mean() / (tight < 128).mean() < 5  # ink, not a blank
    assert once[:h, :w].std() > 10
    label = fig.text(-0.04, 0.5, "x", ha="right")  # left of the figure, within the margin
    assert run_mod.save_tight(fig, tmp_path / "wider.png")
    assert Image.open(tmp_path / "wider.png").width > once.shape[1] + 20
    label.set_x(-0.08)  # now across the enlarged canvas's edge (0.5 in): left to savefig
    assert not run_mod.save_tight(fig, tmp_path / "outside.png")
    assert not (tmp_path / "outside.png").exists()
    plt.close(fig)


def test_the_pressure_figure_of_the_pneumatic_brake_reads_its_valves_pipe(tmp_path):
    """A pneumatic wagon brake's pipe quantity is its valve's gauge pipe pressure: charged
    (600 kPa) at the start and vented by an emergency at 2 s; the figure is drawn (it was
    skipped with a warning when it read the calibrated cylinder's reduction)."""
    tr = Train.from_types(SMALL, gear="lookup", v0=40 / 3.6, brake="pneumatic",
                          brake_commands=[C(2.0, "emergency")])
    res = tr.simulate(8.0, dt=0.05)
    names, to_pressure = pipe_pressure_names(tr, tr.brakes)
    assert names == ["brk2.pipe_gauge", "brk3.pipe_gauge", "brk4.pipe_gauge"]
    p = to_pressure(series(res, names))
    assert p[:, 0] == pytest.approx(600e3, abs=100.0)
    assert p[:, -1].max() < 100e3  # vented by the emergency
    summary = summarise(tr, res)
    figs = plots(tr, res, summary, tmp_path)
    assert "pressures.png" in {f.rsplit("/", 1)[-1] for f in figs}
    assert not any(w.startswith("figure:") for w in summary["warnings"])
