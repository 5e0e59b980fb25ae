"""Issue 22: the emergency pneumatic run's IDAS step count, truncated at 10, 20, 35 and 50 s
(the study's train, tolerances and first step; steps, error-test and convergence failures,
CPU s), to compare two code versions whose values differ by rounding only: the counts
scatter by +-13 % with such changes, without a trend (docs/architecture.md section 5, "The
third pass").  Prints; run with the checkout to measure first on the path:

    PYTHONPATH=REPO python benchmarks/pneumatic_step_scatter.py

(benchmarks/results/pneumatic_step_scatter.txt: this worktree and main, 2026-12-22.)
"""

import numpy as np
from ltdmodel.studies import emergency_braking, rigs

import ltdmodel as ltd

ENDS = (10.0, 20.0, 35.0, 50.0)  # s


def main():
    print(ltd.__file__)
    model = ltd.compile(emergency_braking.build("wedge", None, brake="pneumatic"))
    for t_end in ENDS:
        t = np.linspace(0.0, t_end, int(round(t_end / rigs.DT)) + 1)
        res = ltd.simulate(model, t, progress=False, **rigs.TOLERANCES)
        st = res.stats
        print(t_end, st["nsteps"], st["netfails"], st["nncfails"], f"{res.cpu_time:.1f}",
              flush=True)


if __name__ == "__main__":
    main()
