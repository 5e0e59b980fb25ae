"""``ltd optimise``: the JSON of an optimum known in closed form on a two-wagon consist,
and the usage errors, each naming the option or input at fault."""

import json

import pytest

from ltdmodel.cli.ltd import main

#: two C80 wagons coasting at 72 km/h (their brake command after the run)
CONSIST = """name = "rake"
initial_speed_kmh = 72.0

[brake]
command_time_s = 1000.0

[[vehicles]]
type = "C80"
count = 2
"""
LIMIT = 1e5 * 9.81 / 2000  # N: m g (a2 - a1) / 2000 for a2 - a1 = 1 N/kN


@pytest.fixture
def consist(tmp_path):
    path = tmp_path / "rake.toml"
    path.write_text(CONSIST)
    return path


def run(capsys, *argv):
    status = main(["optimise", *map(str, argv)])
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.mark.parametrize("extra", [[], ["--sensitivity-abstol", "1e-4"],
                                   ["--cheap-trials", "--no-ipopt-scaling"]])
def test_the_json_holds_the_analytic_optimum(consist, capsys, extra):
    """The rear wagon's Davis constant a2 in [0, 4] N/kN, the front's at the catalogue's
    0.92: the work of the resistances is the more negative the larger a2, and the
    coupler carries m g (a2 - a1) / 2000 (the speed terms cancel between equal wagons),
    so with that force at most m g / 2000 the optimum is a2 = a1 + 1 = 1.92."""
    status, out, _ = run(capsys, consist, "--vary", "veh2.davis_a=0:4", "--minimise",
                         "energy.resistance_grade", "--subject-to", f"cpl1.f<={LIMIT}",
                         "--t-end", 40, "--dt", 0.05, "--grid", 2, "--json", *extra)
    assert status == 0
    r = json.loads(out)
    assert {"optimum", "objective_start", "objective", "constraints", "verified",
            "evaluations"} <= set(r)
    assert r["optimum"]["veh2.davis_a"] == pytest.approx(1.92, abs=1e-3)
    assert r["constraints"][f"cpl1.f<={LIMIT}"] == pytest.approx(LIMIT, rel=1e-3)
    assert r["verified"] is True
    assert r["objective"] < r["objective_start"] < 0
    assert r["evaluations"] >= r["evaluation_counts"]["plain_runs"] == 1 + 2 + 1


@pytest.mark.parametrize("argv, message", [
    (["--vary", "veh2.davis_a"], "argument --vary: write P=LOW:HIGH, got 'veh2.davis_a'"),
    (["--vary", "veh2.davis_a=4:0"],
     "argument --vary: veh2.davis_a: LOW must be below HIGH, got 4:0"),
    (["--vary", "veh2.davis_a=a:4"],
     "argument --vary: bounds of 'veh2.davis_a' must be numbers, got 'a:4'"),
    (["--vary", "h1=0.1:0.3", "--vary", "h1=0.2:0.3"], "argument --vary: h1 is given twice"),
    (["--vary", "h1=0.1:0.3", "--design", "half", "--grid", "3"],
     "argument --design: half is a two-level design: give --grid 2"),
    (["--vary", "h1=0.1:0.3", "--subject-to", "distance<1.05x"],
     "argument --subject-to: constraint 'distance<1.05x' cannot be read: write "
     "OUTPUT<=VALUE, OUTPUT>=VALUE or OUTPUT<=FACTORx (relative to the starting point), "
     "e.g. distance<=1.05x"),
])
def test_usage_errors_name_the_option(consist, capsys, argv, message):
    status, _, err = run(capsys, consist, *argv, "--minimise", "max_buff")
    assert status == 2
    assert err.strip().splitlines()[-1] == f"ltd optimise: error: {message}"


def test_unknown_parameters_and_outputs_are_named(consist, capsys):
    status, _, err = run(capsys, consist, "--vary", "h7=0:1", "--minimise", "distance",
                         "--t-end", 1)
    assert status == 2
    assert err.strip() == ("ltd optimise: error: unknown parameter 'h7': no parameter of "
                           "train 'rake' matches it")
    status, _, err = run(capsys, consist, "--vary", "h1=0.1:0.3", "--minimise", "distance",
                         "--subject-to", "final_sped<=0.1", "--t-end", 1)
    assert status == 2
    assert err.strip().startswith("ltd optimise: error: unknown output 'final_sped': not "
                                  "max_force, max_buff, max_draft, distance, final_speed, "
                                  "energy.TERM or a variable of the train (")
