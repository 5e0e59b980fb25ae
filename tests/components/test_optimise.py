"""components.train.optimise: an optimum known in closed form, and the errors of bad
decision variables, constraints and outputs."""

import numpy as np
import pytest
from ltdmodel.components.train.optimise import (
    CONSTRAINT_TOL,
    IPOPT_OPTIONS,
    Constraint,
    candidate_points,
    optimise,
)
from ltdmodel.components.train.train import Train

import ltdmodel as ltd
from ltdmodel.errors import ModelError
from ltdmodel.solvers.sensitivity import Final

G = 9.81
MASS = 1e5  # kg, a C80 wagon (catalogue)


def rake():
    """Two C80 wagons coasting at 72 km/h on level track (no brake command in the run)."""
    return Train.from_types(["C80", "C80"], v0=20.0, params={"t_brake": 1e3},
                            name="rake")


@pytest.fixture(scope="module")
def two_wagons():
    train = rake()
    return train, ltd.compile(train)


def test_the_two_wagon_optimum_is_the_analytic_vertex(two_wagons):
    """Two equal wagons with Davis constant terms a1, a2 (N/kN): once the start's transient
    has died, the coupler carries m g (a2 - a1) / 2000 (the speed terms are the same for
    both wagons and cancel), and the work of the resistances is the more negative the
    larger a1 and a2.  Minimising that work with the coupler force at most m g / 2000
    (a2 - a1 <= 1) in a1 in [0, 2], a2 in [0, 4]: a1 at its bound 2, a2 = a1 + 1 = 3."""
    train, model = two_wagons
    limit = MASS * G / 2000
    r = optimise(train, {"veh1.davis_a": (0.0, 2.0), "veh2.davis_a": (0.0, 4.0)},
                 "energy.resistance_grade", [f"cpl1.f<={limit}"], t_end=40.0, dt=0.05,
                 grid=2, max_iter=30, model=model)
    assert r["optimum"]["veh1.davis_a"] == pytest.approx(2.0, abs=1e-4)
    assert r["optimum"]["veh2.davis_a"] == pytest.approx(3.0, abs=1e-3)
    assert r["constraints"][f"cpl1.f<={limit}"] == pytest.approx(limit, rel=1e-3)
    assert r["verified"] and r["verification"]["constraints_met"]
    assert r["objective"] < r["verification"]["best_feasible_grid"] < r["objective_start"]
    counts = r["evaluation_counts"]
    assert counts["plain_runs"] == 1 + 4 + 1  # the starting point, the grid, the check
    assert r["evaluations"] == pytest.approx(
        counts["plain_runs"] + counts["gradient_runs"] * counts["gradient_run_cost"])


def test_cheap_trials_find_the_vertex_with_value_runs(two_wagons):
    """The same optimum with IPOPT's trial points evaluated by value runs: fewer
    gradient runs than points IPOPT visited, each kind counted."""
    train, model = two_wagons
    limit = MASS * G / 2000
    r = optimise(train, {"veh1.davis_a": (0.0, 2.0), "veh2.davis_a": (0.0, 4.0)},
                 "energy.resistance_grade", [f"cpl1.f<={limit}"], t_end=40.0, dt=0.05,
                 grid=2, max_iter=30, model=model, cheap_trials=True)
    assert r["optimum"]["veh1.davis_a"] == pytest.approx(2.0, abs=1e-4)
    assert r["optimum"]["veh2.davis_a"] == pytest.approx(3.0, abs=1e-3)
    assert r["verified"]
    c = r["evaluation_counts"]
    assert c["value_runs"] >= 1 and c["gradient_runs"] >= 1
    assert r["evaluations"] == pytest.approx(c["plain_runs"] + c["gradient_runs"]
                                             * c["gradient_run_cost"] + c["value_runs"]
                                             * c["value_run_cost"])


def test_a_flat_iteration_stops_ipopt(two_wagons):
    """With min_improvement 0.5 the first iteration, which improves the objective (the
    work of the resistances, divided by the grid's best) by a few per cent, stops IPOPT:
    its own status User_Requested_Stop, not a failure; the point is verified."""
    train, model = two_wagons
    limit = MASS * G / 2000
    kw = dict(t_end=40.0, dt=0.05, grid=2, max_iter=30, model=model)
    vary = {"veh1.davis_a": (0.0, 2.0), "veh2.davis_a": (0.0, 4.0)}
    full = optimise(train, vary, "energy.resistance_grade", [f"cpl1.f<={limit}"], **kw)
    r = optimise(train, vary, "energy.resistance_grade", [f"cpl1.f<={limit}"],
                 min_improvement=0.5, **kw)
    assert r["ipopt"]["status"] == "User_Requested_Stop" and r["ipopt"]["stopped_flat"]
    assert not r["ipopt"]["failed"] and r["verified"]
    assert r["ipopt"]["iterations"] == 1 < full["ipopt"]["iterations"]
    assert (r["evaluation_counts"]["gradient_runs"]
            < full["evaluation_counts"]["gradient_runs"])
    with pytest.raises(ModelError) as err:
        optimise(train, vary, "energy.resistance_grade", min_improvement=0.0, **kw)
    assert str(err.value) == "min_improvement must be positive, got 0.0"


def test_a_relative_constraint_is_relative_to_the_starting_point():
    c = Constraint("distance<=1.05x")
    assert (c.output, c.op, c.relative) == ("distance", "<=", True)
    assert c.limit(1000.0) == pytest.approx(1050.0)
    assert Constraint("final_speed >= 0.1").limit(7.0) == 0.1
    assert Constraint("max_buff[3-5]@1:2<=2e5").output == "max_buff[3-5]@1:2"


@pytest.mark.parametrize("text", ["distance<1.05x", "distance<=", "<=3", "distance<=1.05y"])
def test_an_unreadable_constraint_is_named(text):
    with pytest.raises(ModelError) as err:
        Constraint(text)
    assert str(err.value) == (
        f"constraint '{text}' cannot be read: write OUTPUT<=VALUE, OUTPUT>=VALUE or "
        "OUTPUT<=FACTORx (relative to the starting point), e.g. distance<=1.05x")


@pytest.mark.parametrize("vary, minimise, subject_to, message", [
    ({"veh1.davis_a": (2.0, 1.0)}, "distance", [],
     "decision variable 'veh1.davis_a': LOW must be below HIGH, got 2:1"),
    ({"veh1.davis_a": (1.0, float("inf"))}, "distance", [],
     "decision variable 'veh1.davis_a': bounds must be finite, got 1:inf"),
    ({"h7": (0.0, 1.0)}, "distance", [],
     "unknown parameter 'h7': no parameter of train 'rake' matches it"),
    ({}, "distance", [], "give at least one decision variable (--vary P=LOW:HIGH)"),
    ({"h1": (0.1, 0.3)}, "max_bluff", [],
     "unknown output 'max_bluff': the largest forces are max_force, max_buff and "
     "max_draft, optionally with couplings [3-20] and a window @T0:T1"),
    ({"h1": (0.1, 0.3)}, "distance", ["distance<=1.05x"],
     "output 'distance' is both the objective and constrained: constrain another output"),
])
def test_bad_input_is_named_before_any_run(two_wagons, vary, minimise, subject_to, message):
    train, model = two_wagons
    with pytest.raises(ModelError) as err:
        optimise(train, vary, minimise, subject_to, t_end=1.0, model=model)
    assert str(err.value) == message


def test_constraints_no_grid_point_meets_are_reported(two_wagons):
    train, model = two_wagons
    with pytest.raises(ModelError) as err:
        optimise(train, {"veh1.davis_a": (0.0, 2.0)}, "distance", ["final_speed>=30"],
                 t_end=1.0, dt=0.1, grid=2, model=model)
    assert str(err.value) == ("no point of the 2-point grid meets the constraints "
                              "final_speed>=30: relax them or widen the bounds")


def test_an_ipopt_failure_is_not_a_verified_optimum(two_wagons):
    """Gradient runs that IDAS cannot finish (3 steps allowed) make IPOPT stop at its
    start with Invalid_Number_Detected: the best grid point comes back, not verified,
    with the status and a warning, and the failed gradient runs are counted."""
    train, model = two_wagons
    limit = MASS * G / 2000
    r = optimise(train, {"veh1.davis_a": (0.0, 2.0), "veh2.davis_a": (0.0, 4.0)},
                 "energy.resistance_grade", [f"cpl1.f<={limit}"], t_end=40.0, dt=0.05,
                 grid=2, model=model, gradient_tolerances={"max_num_steps": 3})
    assert r["ipopt"]["status"] == "Invalid_Number_Detected" and r["ipopt"]["failed"]
    assert r["verified"] is False
    assert r["warnings"][0] == ("IPOPT failed (Invalid_Number_Detected): the optimum is not "
                                "verified; the best point that a plain run verified is "
                                "reported")
    assert r["optimum"] == r["start"] == {"veh1.davis_a": 2.0, "veh2.davis_a": 0.0}
    assert r["objective"] == r["verification"]["best_feasible_grid"]
    counts = r["evaluation_counts"]
    assert counts["gradient_runs"] >= 1
    assert counts["plain_runs"] == 1 + 4  # IPOPT did not move: its start's run checks it
    assert r["evaluations"] == pytest.approx(
        counts["plain_runs"] + counts["gradient_runs"] * counts["gradient_run_cost"])


class Misled:
    """The coupler force at the end of the run as the objective, whose smooth form points
    the other way (minus that force): IPOPT climbs to the bound where the true value is
    worst."""

    name = "misled"

    def true_value(self, res):
        return float(res["cpl1.f"][-1])

    def spec(self, res, sharpness):
        return Final(lambda m: -m.expression("cpl1.f"), label=self.name, scale=100.0)


def test_the_best_verified_point_is_returned_not_ipopts_last(two_wagons):
    """The coupler force grows with the rear wagon's Davis constant a2 (m g (a2 - a1) /
    2000); IPOPT, misled, ends at a2 = 4, which the plain run finds worse than the grid's
    a2 = 0: that grid point is the optimum, with a warning naming both values."""
    train, model = two_wagons
    r = optimise(train, {"veh2.davis_a": (0.0, 4.0)}, "misled", t_end=40.0, dt=0.05,
                 grid=2, model=model, outputs={"misled": Misled()})
    end = r["verification"]["ipopt_end"]
    assert end["point"]["veh2.davis_a"] == pytest.approx(4.0, abs=1e-3)
    assert r["optimum"] == {"veh2.davis_a": 0.0} and r["verification"]["optimum_is"] == "grid"
    assert r["objective"] == r["verification"]["best_feasible_grid"] < end["objective"]
    assert r["objective"] == pytest.approx(-0.92 * MASS * G / 2000, rel=1e-3)
    assert r["verified"] is True
    assert r["warnings"] == [
        f"IPOPT's end point is worse ({end['objective']:.6g} against {r['objective']:.6g}): "
        "the best feasible starting candidate, IPOPT's start, is reported"]


def test_the_verification_accepts_what_ipopt_accepts():
    """IPOPT meets a constraint to its constr_viol_tol (1e-4, absolute); the verification
    takes that slack, relative for limits above 1 in SI."""
    assert IPOPT_OPTIONS["ipopt.constr_viol_tol"] == CONSTRAINT_TOL == 1e-4
    speed = Constraint("final_speed<=0.1")
    assert speed.met(0.1 + 0.5e-4, 0.1) and not speed.met(0.1 + 2e-4, 0.1)
    assert not speed.met(0.1 + 0.5e-4, 0.1, slack=0.0)
    distance = Constraint("distance>=0.99x")
    assert distance.met(1000.0 - 0.05, 1000.0) and not distance.met(1000.0 - 0.2, 1000.0)


def test_the_half_design_holds_every_pair_of_bounds():
    """The half fraction of the two-level grid: 2^(k-1) corners, and for any two
    variables all four combinations of their bounds (k >= 3); fewer variables: the full
    grid."""
    lo, hi = np.zeros(4), np.arange(1.0, 5.0)
    pts = candidate_points(lo, hi, 2, "half")
    assert len(pts) == 8 and len({tuple(p) for p in pts}) == 8
    for i in range(4):
        for j in range(i + 1, 4):
            assert {(p[i] > 0, p[j] > 0) for p in pts} == {(a, b) for a in (False, True)
                                                            for b in (False, True)}
    assert len(candidate_points(lo[:2], hi[:2], 2, "half")) == 4
    with pytest.raises(ModelError) as err:
        candidate_points(lo, hi, 3, "half")
    assert str(err.value) == "design 'half' is a two-level design: give grid=2, got 3"
