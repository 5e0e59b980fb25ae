"""The memory of CasADi's integrator on an output grid: its dense output pattern.

A CasADi integrator over ``n`` output times returns ``xf`` as a dense ``nx x n`` matrix,
and its Sparsity stores a 64-bit row index per entry: 8 bytes per output value held as
long as the integrator lives, built through a transient of the same size (the peak of its
construction is twice that), on top of the trajectory itself (ltdmodel.solvers.simulate
writes IDAS's output straight into one numpy array).  Measured in fresh processes: the
process's peak resident memory (``ru_maxrss``) after building a pure-CasADi integrator of
``nx`` decaying states (no model) on grids of 2 and of ``n`` times, and after one dense
Sparsity of the same shape, beside the size of the trajectory (``nx n`` doubles).  The
cases are freight_30 with the pneumatic brake (499 states, 22,001 times: issue 23's
outputs benchmark, ``--dt`` 0.05 s over 1,100 s) and the 212-vehicle 1+1 train with the
calibrated brake over its 30-minute route (about 850 states, 36,001 times).

Usage: PYTHONPATH=. python benchmarks/casadi_grid_memory.py  (writes
benchmarks/results/casadi_grid_memory.json).  Measurement only.
"""

import json
import subprocess
import sys
from pathlib import Path

OUT = Path(__file__).parents[1] / "benchmarks" / "results" / "casadi_grid_memory.json"
CASES = (("freight_30 pneumatic", 499, 22001), ("shuohuang_1p1_drive calibrated", 850, 36001))
PROBE = """
import resource, sys, casadi as ca, numpy as np
nx, n, what = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
x = ca.SX.sym("x", nx)
if what == "integrator":
    F = ca.integrator("F", "idas", {"x": x, "ode": -x}, 0.0, list(np.linspace(0, 1, n)[1:]), {})
elif what == "pattern":
    s = ca.Sparsity.dense(nx, n - 1)
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) / 1024)
"""


def probe(nx, n, what):
    out = subprocess.run([sys.executable, "-c", PROBE, str(nx), str(n), what],
                         capture_output=True, text=True, check=True).stdout
    return float(out)


def main():
    rows = []
    for name, nx, n in CASES:
        row = {"case": name, "nx": nx, "n": n,
               "trajectory_MB": nx * (n - 1) * 8 / 2**20,
               "integrator_2_times_MB": probe(nx, 2, "integrator"),
               "integrator_n_times_MB": probe(nx, n, "integrator"),
               "dense_pattern_MB": probe(nx, n, "pattern")}
        rows.append(row)
        print(json.dumps(row), flush=True)
    OUT.write_text(json.dumps({"rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
