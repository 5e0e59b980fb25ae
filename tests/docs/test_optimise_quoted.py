"""The figures docs/optimisation.md quotes from the ltd optimise benchmarks
(benchmarks/results/bench_optimise*.json, bench_gradient_runs.txt) are those runs' (the
docs' rule: generated or test-checked, never retyped)."""

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"


def docs():
    return " ".join((ROOT / "docs" / "optimisation.md").read_text().split())


def result(stem):
    return json.loads((RESULTS / f"{stem}.json").read_text())


def test_the_committed_run_meets_the_target_as_quoted():
    r = result("bench_optimise")
    c = r["evaluation_counts"]
    text = docs()
    assert r["verified"] and r["evaluations"] <= 30
    assert r["argv"][-7:] == ["--design", "half", "--min-improvement", "0.01",
                              "--no-ipopt-scaling", "--sensitivity-abstol", "1e-4"]
    assert "--cheap-trials" not in r["argv"]
    for quoted in (f"met in {r['evaluations']:.1f} plain-run equivalents",
                   f"**{r['evaluations']:.1f} plain-run equivalents, verified**: "
                   f"{c['plain_runs']} plain runs ({c['plain_run_cpu_s']:.1f} s CPU each) "
                   f"and {c['gradient_runs']} runs with gradients at "
                   f"{c['gradient_run_cost']:.2f} plain runs each",
                   f"Largest buff force {r['objective'] / 1e3:.1f} kN against "
                   f"{r['objective_start'] / 1e3:.1f} kN as written and "
                   f"{r['verification']['best_feasible_grid'] / 1e3:.1f} kN at the best grid "
                   "point",
                   f"Wall time {r['wall_time_s']:.0f} s at a load of {r['load_average'][0]:.1f}"):
        assert quoted in text, quoted
    guide = " ".join((ROOT / "docs" / "user-guide.md").read_text().split())
    assert f"({r['evaluations']:.1f} plain-run equivalents, verified)" in guide
    assert r["ipopt"]["iterations"] == 1 and r["verification"]["optimum_is"] == "ipopt_end"
    t = result("bench_optimise_cheap_trials")
    ct = t["evaluation_counts"]
    assert t["optimum"] == r["optimum"] and t["objective"] == r["objective"]
    assert (f"the same iterates and optimum to the last digit, {t['evaluations']:.1f} "
            f"plain-run equivalents: {ct['gradient_runs']} runs with gradients at "
            f"{ct['gradient_run_cost']:.2f} and one value run at "
            f"{ct['value_run_cost']:.2f}") in text
    assert ct["value_runs"] == 1


def test_the_earlier_runs_are_quoted_from_their_files():
    text = docs()
    r = result("bench_optimise_full_grid")
    c = r["evaluation_counts"]
    for quoted in (f"largest buff force {r['objective'] / 1e3:.1f} kN against "
                   f"{r['objective_start'] / 1e3:.1f} kN as written",
                   f"{r['verification']['best_feasible_grid'] / 1e3:.1f} kN: IPOPT moved",
                   f"cost {r['evaluations']:.1f} plain-run equivalents",
                   f"{c['plain_runs']} plain runs (the starting point, 8 grid points",
                   f"{c['plain_run_cpu_s']:.1f} s CPU each) and {c['gradient_runs']} runs "
                   f"with gradients at {c['gradient_run_cost']:.2f} plain runs each"):
        assert quoted in text, quoted
    r2 = result("bench_optimise_full_grid_max_iter_2")
    assert (f"{r2['evaluations']:.1f} plain-run equivalents "
            f"({r2['evaluation_counts']['gradient_runs']} runs with gradients") in text
    assert f"verified, {r2['objective'] / 1e3:.1f} kN" in text and r2["verified"]
    h = result("bench_optimise_half_stop")
    ch = h["evaluation_counts"]
    assert f"best grid point {h['verification']['best_feasible_grid'] / 1e3:.1f} kN" in text
    assert (f"{h['evaluations']:.1f} plain-run equivalents: that one iteration took "
            f"{ch['gradient_runs']} runs with gradients at {ch['gradient_run_cost']:.2f} "
            "plain runs each") in text
    assert ch["plain_runs"] == 6 and h["ipopt"]["iterations"] == 1


def test_the_lever_table_is_the_committed_run():
    lines = (RESULTS / "bench_gradient_runs.txt").read_text().splitlines()[1:]
    text = (ROOT / "docs" / "optimisation.md").read_text()
    block = text.split("<!-- bench_gradient_runs:begin", 1)[1].split(
        "<!-- bench_gradient_runs:end -->", 1)[0].splitlines()[1:]
    assert block == lines
    r = json.loads((RESULTS / "bench_gradient_runs.json").read_text())
    v = {e["variant"]: e for e in r["variants"]}
    loose = v["forward, reltol 1e-6, directions' abstol 1e-4"]["cost"]
    flat = docs()
    value = v["value run, reltol 1e-6 (one direction unchecked)"]
    for quoted in (f"costs {loose:.2f} plain runs instead of "
                   f"{v['forward, reltol 1e-6']['cost']:.2f}",
                   f"cost {v['forward, reltol 1e-6, directions unchecked']['cost']:.2f} here",
                   f"{v['adjoint, reltol 1e-4']['cost']:.2f} plain runs at reltol 1e-4, "
                   f"against the forward method's {v['forward, reltol 1e-4']['cost']:.2f}",
                   f"costs about as much per run ({loose:.2f} against "
                   f"{v['forward, reltol 1e-4']['cost']:.2f})",
                   f"({value['steps']:,} against {r['plain_run_steps']:,}) but costs "
                   f"{value['cost']:.2f} plain runs"):
        assert quoted in flat, quoted
