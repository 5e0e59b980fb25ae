"""Issue 26's target for ``ltd optimise`` on the sample distributed-power consist
(studies/consists/dp_2p40p1.toml): its minimum service application given as two brake
commands (50 kPa at 200 s, deepened to 80 kPa at 215 s), the decision variables the two
command times and the remote's radio lag; minimise the largest buff force of the braking
(200-250 s) with at most 1 % more distance than the consist as written.  Target: at most
30 plain-run equivalents (``evaluations``, docs/optimisation.md) and a verified optimum.
The run uses the levers of docs/optimisation.md ("The target on the sample consist"): the
half fraction of the 2 x 2 x 2 grid, IPOPT stopped once an iteration improves the
objective by less than the verification's 1 %, no IPOPT scaling, and gradient runs at
the plain runs' tolerances with the directions' abstol 1e-4.  Output in
benchmarks/results/bench_optimise.{txt,json}.

    PYTHONPATH=. python benchmarks/bench_optimise.py [--max-iter N] [--variant V]

(--max-iter other than 5 writes bench_optimise[_V]_max_iter_N.{txt,json}; --variant
full_grid is the command line of the first run, without the levers, half_stop the second,
with the first two levers, cheap_trials the third, with --cheap-trials as well:
bench_optimise_V.{txt,json}.)
"""

import argparse
import json
import os
import shutil
import tempfile
import time
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

from ltdmodel.cli.ltd import main as ltd

ROOT = Path(__file__).resolve().parent.parent
CONSISTS = ROOT / "studies" / "consists"
RESULTS = Path(__file__).resolve().parent / "results"
SINGLE = "command_time_s = 200.0\nreduction_kPa = 50.0              # minimum service " \
         "reduction (brake.toml)\n"
TWO = """
[[brake.commands]]
time_s = 200.0
kind = "service"
reduction_kPa = 50.0

[[brake.commands]]
time_s = 215.0
kind = "service"
reduction_kPa = 80.0
"""
ARGV = ["--vary", "brake.commands[1].time=195:205", "--vary",
        "brake.commands[2].time=210:225", "--vary", "slave_lag=0:5",
        "--minimise", "max_buff@195:250", "--subject-to", "distance<=1.01x",
        "--t-end", "250", "--dt", "0.05", "--grid", "2", "--max-iter", "{max_iter}",
        "--json"]
#: the command line's tail of each run: the levers (docs/optimisation.md)
VARIANTS = {
    "": ["--design", "half", "--min-improvement", "0.01", "--no-ipopt-scaling",
         "--sensitivity-abstol", "1e-4"],
    "full_grid": ["--gradient-reltol", "1e-4"],
    "half_stop": ["--gradient-reltol", "1e-4", "--design", "half", "--min-improvement",
                  "0.01"],
    "cheap_trials": ["--design", "half", "--min-improvement", "0.01", "--cheap-trials",
                     "--no-ipopt-scaling", "--sensitivity-abstol", "1e-4"],
}


def consist(folder):
    """dp_2p40p1.toml with its single application as two commands (and its route)."""
    text = (CONSISTS / "dp_2p40p1.toml").read_text(encoding="utf-8")
    assert SINGLE in text, "dp_2p40p1.toml's [brake] lines changed: update SINGLE"
    text = text.replace(SINGLE, "").replace("\n[couplings]", TWO + "\n[couplings]", 1)
    path = Path(folder) / "dp_2p40p1_two_commands.toml"
    path.write_text(text, encoding="utf-8")
    shutil.copy(CONSISTS / "dp_route.toml", Path(folder) / "dp_route.toml")
    return path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-iter", type=int, default=5)
    ap.add_argument("--variant", choices=[v for v in VARIANTS if v], default="",
                    help="an earlier run's command line (default: all the levers)")
    a = ap.parse_args()
    argv = [x.format(max_iter=a.max_iter) for x in ARGV] + VARIANTS[a.variant]
    stem = ("bench_optimise" + (f"_{a.variant}" if a.variant else "")
            + ("" if a.max_iter == 5 else f"_max_iter_{a.max_iter}"))
    with tempfile.TemporaryDirectory() as folder:
        path = consist(folder)
        t0 = time.perf_counter()
        out = StringIO()
        with redirect_stdout(out):
            status = ltd(["optimise", str(path), *argv])
        wall = time.perf_counter() - t0
    r = json.loads(out.getvalue())
    r["consist"] = "dp_2p40p1.toml with two brake commands (benchmarks/bench_optimise.py)"
    r["argv"], r["exit_status"], r["wall_time_s"] = argv, status, wall
    r["load_average"] = os.getloadavg()
    met = r["verified"] and r["evaluations"] <= 30
    c = r["evaluation_counts"]
    lines = [f"bench_optimise {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: "
             f"ltd optimise {r['consist']}", "  " + " ".join(argv)]
    lines += [f"  {n}: {v:.4g} (starting point {r['baseline'][n]:g}, IPOPT from "
              f"{r['start'][n]:g})" for n, v in r["optimum"].items()]
    lines += [f"  {r['minimise']}: {r['objective'] / 1e3:.1f} kN (starting point "
              f"{r['objective_start'] / 1e3:.1f} kN, best grid point "
              f"{r['verification']['best_feasible_grid'] / 1e3:.1f} kN)"]
    lines += [f"  {k}: {v:.2f} (limit {r['limits'][k]:.2f})"
              for k, v in r["constraints"].items()]
    lines += [f"  IPOPT {r['ipopt']['iterations']} iterations ({r['ipopt']['status']}); "
              f"{c['plain_runs']} plain runs ({c['plain_run_cpu_s']:.1f} s CPU each) and "
              f"{c['gradient_runs']} runs with gradients at {c['gradient_run_cost']:.2f} "
              f"plain runs each: {r['evaluations']:.1f} plain-run equivalents; verified: "
              f"{r['verified']}; wall {wall:.0f} s at load {r['load_average'][0]:.1f}",
              f"  value runs: {c.get('value_runs', 0)} at {c.get('value_run_cost', 0):.2f} "
              f"plain runs each",
              f"  IDAS steps: {c['plain_run_steps']:,.0f} per plain run, "
              f"{c['gradient_run_steps']:,.0f} per run with gradients; the optimum is "
              + {"ipopt_end": "IPOPT's end point", "grid": "the best grid point"}[
                  r["verification"]["optimum_is"]]]
    lines += [f"  warning: {w}" for w in r["warnings"]]
    lines += [f"target (at most 30 evaluations, verified): {'met' if met else 'NOT met'}"]
    text = "\n".join(lines)
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{stem}.txt").write_text(text + "\n", encoding="utf-8")
    (RESULTS / f"{stem}.json").write_text(json.dumps(r, indent=2) + "\n",
                                                 encoding="utf-8")


if __name__ == "__main__":
    main()
