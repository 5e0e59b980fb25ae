"""Issue 22: the compiled residual's and Jacobian's cost per call alone, for an A/B
comparison of two code versions on the shared machine, where whole runs are too noisy
(their step counts move by +-13 % with rounding-level changes, their CPU time with the
machine's load).

    PYTHONPATH=REPO python benchmarks/bench_pneumatic_calls.py CASE BRAKE [--out FILE]

``REPO`` is the checkout whose ``ltdmodel`` is measured (this worktree, or another one for
the comparison).  CASE: ``full-service`` or ``emergency``, BRAKE: ``calibrated`` or
``pneumatic`` (the studies' trains, benchmarks/bench_pneumatic_profile.py).  The model is
run 10 s from the command, and at that state the library's daeF and jacF and each residual
kernel are timed alone, the least of five batches each (CPU time).  Prints one line and
appends it to ``--out`` (default benchmarks/results/bench_pneumatic_calls.txt).
"""

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import bench_pneumatic_profile as bp  # noqa: E402
from ltdmodel.studies import rigs  # noqa: E402

import ltdmodel as ltd  # noqa: E402

T_STATE = 10.0  # s: the state the calls are timed at


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=tuple(bp.T_END))
    ap.add_argument("brake", choices=("calibrated", "pneumatic"))
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"
                                         / "bench_pneumatic_calls.txt"))
    a = ap.parse_args()
    model = ltd.compile(bp.build(a.case, a.brake, None))
    t = np.linspace(0.0, T_STATE, int(round(T_STATE / rigs.DT)) + 1)
    res = ltd.simulate(model, t, progress=False, **rigs.TOLERANCES)
    xs = res.x[:, -1] / model.state_nominal
    load = os.getloadavg()[0]
    r, j = bp.call_costs(model, xs, T_STATE, repeat=300)
    k = bp.kernel_costs(model, xs, T_STATE)
    line = (f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} {Path(ltd.__file__).parents[1]}"
            f" {a.case} {a.brake}: load {load:.1f}; residual {r:.1f} us, Jacobian {j:.1f} us "
            f"per call; residual kernels {np.nansum([q['us_per_call'] for q in k]):.1f} us: "
            + ", ".join(f"{q['template']} {q['us_per_call']:.1f}" for q in k
                        if q["us_per_call"] >= 1.0))
    print(line, flush=True)
    with open(a.out, "a") as fh:
        fh.write(line + "\n")


if __name__ == "__main__":
    main()
