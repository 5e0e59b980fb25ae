"""The 848-vehicle brake (benchmarks/bench_build.py's ``--integrate-848`` run: 840 wagons
behind 8 HXD1, 100 s, the study's tolerances) in flatten's order of the states (the state
order's window 1) and in the compiler's order (``ltdmodel.compiler.ordering.WINDOW``),
each in a fresh process, one after the other: steps, integration time, distance and the
largest coupler force, to show what the order changes on a long train.

    PYTHONPATH=. python benchmarks/bench_848_order.py [--out benchmarks/results/bench_848_order]

Not a test; the machine's load is printed beside each run.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def one(window):
    """In this process: bench_build's 848-vehicle integration with the order's window."""
    from ltdmodel.compiler import ordering

    ordering.WINDOW = window
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_build

    return bench_build.one_integration()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "bench_848_order")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(one(args.one)))
        return
    from ltdmodel.compiler import ordering

    lines = [f"bench_848_order ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, 2 shared "
             "cores): the 848-vehicle brake, 100 s, in two state orders, fresh processes"]
    runs = []
    for window, label in ((1, "flatten's order (window 1)"),
                          (ordering.WINDOW, f"the compiler's order (window {ordering.WINDOW})")):
        load = " ".join(f"{v:.2f}" for v in os.getloadavg())
        out = subprocess.run([sys.executable, __file__, "--one", str(window)], cwd=ROOT,
                             env=dict(os.environ, PYTHONPATH=str(ROOT)), check=True,
                             capture_output=True, text=True).stdout
        r = dict(json.loads(out.strip().splitlines()[-1]), window=window, order=label, load=load)
        runs.append(r)
        lines.append(f"  {label:32s} {r['steps']:6,d} steps, integration "
                     f"{r['integration_s']:5.1f} s "
                     f"({1e6 * r['integration_s'] / r['steps']:.0f} us/step), distance "
                     f"{r['distance_m']:.2f} m, largest coupler force {r['peak_kN']:.1f} kN; "
                     f"load {load}")
        print(lines[-1], flush=True)
    args.out.with_suffix(".txt").write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps({"runs": runs}, indent=1) + "\n")


if __name__ == "__main__":
    main()
