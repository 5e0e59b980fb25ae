"""``ltd sensitivity``: outputs and parameters by name, the JSON, the errors, and the
sensitivities against central differences of plain runs on a small consist."""

import json

import numpy as np
import pytest

from ltdmodel.cli.ltd import main

#: a 1+3+1+3 distributed-power consist on a descent, a service application at 2 s
CONSIST = """name = "small_dp"
initial_speed_kmh = 50.0
initial_position_m = 150.0
start = "equilibrium"

[route.gradient]
distance_m = [0.0, 100.0, 150.0, 2000.0]
per_mille = [0.0, 0.0, -6.0, -6.0]

[driving]
initial_effort = 0.3

[[brake.commands]]
time_s = 2.0
kind = "service"
reduction_kPa = 100.0

[couplings]
stick_damping_kN_s_per_m = 3000.0

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 3

[[vehicles]]
type = "HXD1"
role = "remote"

[[vehicles]]
type = "C80"
count = 3

[tail]
type = "train-tail-device"

[[schedule]]
time_s = 1.0
effort = 0.0
"""


@pytest.fixture
def consist(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(CONSIST)
    return path


def run(capsys, *argv):
    status = main(["sensitivity", *map(str, argv)])
    out = capsys.readouterr()
    return status, out.out, out.err


def test_unknown_outputs_and_parameters_are_named(consist, capsys):
    status, _, err = run(capsys, consist, "--output", "max_bluff", "--params", "h1",
                         "--t-end", 3)
    assert status == 2
    assert err.strip() == ("ltd sensitivity: error: unknown output 'max_bluff': the "
                           "largest forces are max_force, max_buff and max_draft, "
                           "optionally with couplings [3-20] and a window @T0:T1")
    status, _, err = run(capsys, consist, "--output", "distance", "--params", "h1,h7",
                         "--t-end", 3)
    assert status == 2
    assert err.strip() == ("ltd sensitivity: error: unknown parameter 'h7': no parameter "
                           "of train 'small_dp' matches it")
    status, _, err = run(capsys, consist, "--output", "max_buff[2-9]", "--params", "h1",
                         "--t-end", 3)
    assert err.strip() == ("ltd sensitivity: error: output 'max_buff[2-9]': couplings 2-9 "
                           "outside 1-7 (the train has 7 couplings)")
    status, _, err = run(capsys, consist, "--output", "energy.heat", "--params", "h1",
                         "--t-end", 3)
    assert err.strip() == (
        "ltd sensitivity: error: unknown output 'energy.heat': energy terms are "
        "energy.traction, energy.dynamic_brake, energy.air_brake, "
        "energy.resistance_grade, energy.draft_gears")


def test_numbers_are_checked_while_the_line_is_read(consist, capsys):
    status, _, err = run(capsys, consist, "--output", "distance", "--params", "h1",
                         "--t-end", "nan")
    assert status == 2
    assert "argument --t-end: must be a finite number, got 'nan'" in err
    status, _, err = run(capsys, consist, "--output", "distance", "--params", "h1",
                         "--t-end", 5, "--dt", 10)
    assert "argument --dt: must be <= --t-end (5 s), got 10" in err


def test_parameters_by_name_pattern_type_and_command(consist):
    from ltdmodel.components.train.sensitivity import select_parameters
    from ltdmodel.components.train.train import Train

    import ltdmodel as ltd

    train = Train.from_toml(consist)
    model = ltd.compile(train)
    got = select_parameters(train, model, ["h1", "C80.mass", "cpl1*.k",
                                           "brake.commands[1].time",
                                           "brake.commands[1].reduction", "schedule[1].time"])
    assert got == ["h1", "veh2.mass", "veh3.mass", "veh4.mass", "veh6.mass", "veh7.mass",
                   "veh8.mass", "cpl1.k", "brake_t1", "brake_reduction1", "effort_t1"]


@pytest.mark.slow
def test_sensitivities_match_central_differences_of_plain_runs(consist, capsys):
    """The JSON's keys, and its sensitivities against central differences of plain runs
    that recompute the equilibrium start (Train.simulate(params=)): the distance (a final
    value) w.r.t. the brake command's time and a wagon's mass to 1e-3, the largest buff
    force (true maximum, 10 ms grid) w.r.t. that mass within 10 %; and --smooth-max."""
    from ltdmodel.components.train.sensitivity import TOLERANCES
    from ltdmodel.components.train.train import Train

    status, out, _ = run(capsys, consist, "--output", "max_buff", "--output", "distance",
                         "--params", "brake.commands[1].time,veh4.mass", "--t-end", 12,
                         "--json")
    assert status == 0
    r = json.loads(out)
    assert {"outputs", "sensitivities", "normalised", "method", "finite_difference_check",
            "smooth_maximum"} <= set(r)
    assert r["normalised"] is True and r["method"] == "forward"  # auto: 2 params, 2 outputs
    assert set(r["sensitivities"]) == {"max_buff", "distance"}
    assert set(r["sensitivities"]["distance"]) == {"brake_t1", "veh4.mass"}
    assert r["smooth_maximum"]["max_buff"] <= r["outputs"]["max_buff"]
    # the true maximum is differentiated (Danskin): where it lies, and no close second
    assert r["smooth_max"] is False
    peak = r["peaks"]["max_buff"]
    assert 2.0 < peak["time_s"] < 12.0 and 1 <= peak["coupling"] <= 7
    assert peak["second_peak"]["relative_gap"] > 0.01 and not peak["one_sided"]
    checks = [c for row in r["finite_difference_check"].values() for c in row.values()]
    assert len(checks) == 3
    assert set(checks[0]) == {"sensitivity", "central_difference", "relative_difference",
                              "step", "maximiser_changed"}
    assert all(min(abs(c["step"] / h - 1) for h in (1e-2, 1e-3, 1e-4)) < 1e-9 for c in checks)
    # the check's plain runs at a true maximum's own tightened tolerances
    assert r["stats"]["check_reltol"] == pytest.approx(TOLERANCES["reltol"] * 1e-2)

    train = Train.from_toml(consist)
    # the plain runs 10x tighter than the sensitivities' own: a 2 ms shift of the brake
    # command moves the distance by 1e-5 of itself, which reltol 1e-6 resolves to about
    # 1e-3 of that (its central difference moved by 1e-3 with abstol 1e-8 -> 1e-7)
    tight = {"reltol": TOLERANCES["reltol"] / 10, "abstol": TOLERANCES["abstol"]}

    def plain(name, value):
        res = train.simulate(12.0, dt=0.01, params={name: value}, **tight)
        buff = -min(res[f"cpl{k}.f"].min() for k in range(1, 8))
        return np.array([buff, res["s_head"][-1] - train.s0])

    for name, value, step in (("brake_t1", 2.0, 1e-3), ("veh4.mass", 1e5, 1e-2)):
        yp, ym = plain(name, value * (1 + step)), plain(name, value * (1 - step))
        y0 = np.array([r["outputs"]["max_buff"], r["outputs"]["distance"]])
        cd = (yp - ym) / (2 * step * y0)
        assert r["sensitivities"]["distance"][name] == pytest.approx(cd[1], rel=1e-3)
        if name == "veh4.mass":
            assert r["sensitivities"]["max_buff"][name] == pytest.approx(cd[0], rel=0.1)

    # --smooth-max: the KS differentiated, its value the IDAS quadrature's, which the
    # default run's trapezoid on the 10 ms grid matches
    status, out, _ = run(capsys, consist, "--output", "max_buff", "--params", "veh4.mass",
                         "--t-end", 12, "--smooth-max", "--json")
    assert status == 0
    ks = json.loads(out)
    assert ks["smooth_max"] is True
    assert ks["smooth_maximum"]["max_buff"] == pytest.approx(
        r["smooth_maximum"]["max_buff"], rel=1e-3)
    assert ks["outputs"]["max_buff"] == r["outputs"]["max_buff"]
    assert ks["stats"]["check_reltol"] == TOLERANCES["reltol"]


class TwoPeaks:
    """The largest buff force as the larger of two peaks, F sqrt(c / c0) on coupling 6 at
    about 19.41 s and (1 - gap) F on coupling 7 at 19.24 s, as a function of a parameter
    c (d ln F / d ln c = 1/2 while the first is the larger); a plain "run" is its
    parameter values.  ``below``: the exponent for c < c0 (a kink of the peak itself)."""

    name = "max_buff"
    F, C0 = 361e3, 2.0

    def __init__(self, gap, below=0.5):
        self.gap, self.below = gap, below

    def first(self, run):
        c = run.get("c", self.C0) / self.C0
        return self.F * c ** (0.5 if c >= 1 else self.below)

    def true_value(self, run):
        return max(self.first(run), (1 - self.gap) * self.F)

    def maximiser(self, run):
        c = run.get("c", self.C0) / self.C0
        return (6, 19.41 + 0.1 * (c - 1)) if self.first(run) >= (1 - self.gap) * self.F \
            else (7, 19.24)


def fd_check(peaks):
    from types import SimpleNamespace

    from ltdmodel.components.train.sensitivity import FD_STEP, _fd_check

    s = SimpleNamespace(params=["c"], jacobian=np.array([[0.5]]),
                        values=np.array([peaks.F]))
    out = {"outputs": {"max_buff": peaks.F}, "parameters": {"c": peaks.C0}, "warnings": []}
    check = _fd_check([peaks], s, out, True, FD_STEP, 3, {}, lambda values: values)
    return check["max_buff"]["c"], out["warnings"]


def test_the_check_shrinks_its_step_until_the_maximiser_stays():
    """Peaks 0.17 % apart (as on the sample consist): at +-1 % the maximum passes to the
    second peak, at +-0.1 % it does not, and there the central difference is the
    derivative, 1/2."""
    entry, warnings = fd_check(TwoPeaks(0.0017))
    assert set(entry) == {"sensitivity", "central_difference", "relative_difference",
                          "step", "maximiser_changed"}
    assert entry["step"] == pytest.approx(1e-3)
    assert entry["maximiser_changed"] is False
    assert entry["central_difference"] == pytest.approx(
        (np.sqrt(1.001) - np.sqrt(0.999)) / 0.002, rel=1e-12)
    assert entry["relative_difference"] < 1e-6
    assert warnings == []


def test_a_maximiser_that_changes_within_the_smallest_step_is_one_sided():
    """Peaks 1e-5 apart: even at +-0.01 % (FD_MIN_STEP) the maximum passes to the other
    peak below c0, the central difference is the secant across the kink,
    (sqrt(1.0001) - (1 - 1e-5)) / 2e-4 = 0.30, and the warnings say so."""
    entry, warnings = fd_check(TwoPeaks(1e-5))
    assert entry["step"] == pytest.approx(1e-4)
    assert entry["maximiser_changed"] is True
    assert entry["central_difference"] == pytest.approx(
        (np.sqrt(1.0001) - (1 - 1e-5)) / 2e-4, rel=1e-9)
    assert warnings == [
        "finite-difference check: d max_buff / d c: the maximum passes to another peak "
        "(coupling 7 at 19.240 s) within +-0.01 % of c, the smallest step: the derivative "
        "is one-sided (that of the peak on coupling 6 at 19.410 s) and the central "
        "difference is the secant across the kink",
        "finite-difference check: d max_buff / d c: 0.5 against central differences "
        f"{entry['central_difference']:.4g} at +-0.01 % (67 % apart): the output is not a "
        "smooth function of this parameter at that step, or the smooth maximum does not "
        "follow the true maximum"]


def test_one_sided_differences_that_disagree_shrink_the_step():
    """A kink of the peak itself (d ln F / d ln c = 1/2 above c0, 0.3 below), the
    maximiser the same: the sides disagree at every step, so the smallest is used and the
    central difference is their mean, 0.4."""
    entry, warnings = fd_check(TwoPeaks(0.5, below=0.3))
    assert entry["step"] == pytest.approx(1e-4)
    assert entry["maximiser_changed"] is False
    assert entry["central_difference"] == pytest.approx(0.4, rel=1e-3)
    assert len(warnings) == 1 and "(25 % apart)" in warnings[0]


def test_the_brake_model_is_the_consists_default_or_the_one_asked_for(tmp_path, capsys):
    """The consist names no brake model and gives no calibrated-law key: the pneumatic brake
    (the JSON's brake_model); --brake calibrated chooses the other; --brake pneumatic on a
    file with a calibrated-law key leaves it out with a warning."""
    path = tmp_path / "small.toml"
    path.write_text(CONSIST)
    argv = ("--output", "distance", "--params", "h1", "--t-end", 2, "--dt", 0.1, "--json")
    status, out, _ = run(capsys, path, *argv)
    assert status == 0 and json.loads(out)["brake_model"] == "pneumatic"
    status, out, _ = run(capsys, path, *argv, "--brake", "calibrated")
    assert status == 0 and json.loads(out)["brake_model"] == "calibrated"
    path.write_text(CONSIST.replace("[[brake.commands]]",
                                    "[brake]\nquick_service_kPa = 40.0\n\n[[brake.commands]]", 1))
    status, out, err = run(capsys, path, *argv, "--brake", "pneumatic")
    assert status == 0 and json.loads(out)["brake_model"] == "pneumatic"
    assert ("warning: brake: the pneumatic brake leaves out the consist's calibrated-brake "
            "parameters quick_service") in err
