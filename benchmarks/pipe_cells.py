"""The pneumatic brake's pipe resolution as a speed lever (issue 22): the 1+1 train's
full-service and emergency runs of plot_pneumatic.py with 1 and with the default 2 cells
per vehicle (heat-transfer default), in one process: results (Table 3 distance and force,
emergency wave) and cost (IDAS steps, process CPU time).  Measurement only; writes
benchmarks/results/pipe_cells.json.

    PYTHONPATH=. python benchmarks/pipe_cells.py [OUT.json]

(the committed pipe_cells.json is of IDAS's orders up to 5, before the pneumatic brake's
BDF order 2; pipe_cells_order2.json the same at order 2, the solver default since)
"""

import json
import os
import sys
import time
from pathlib import Path

from ltdmodel.components.brakes.pneumatic.system import CELLS_PER_VEHICLE

import benchmarks.plot_pneumatic as pp

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "benchmarks/results/pipe_cells.json")


def main():
    rows = []
    original = pp.build_train
    for cells in (1, CELLS_PER_VEHICLE):
        pp.build_train = lambda *a, n=cells, **kw: original(*a, cells_per_vehicle=n, **kw)
        for case in pp.CASES:
            cpu = time.process_time()
            out, train, res = pp.run(case, "pneumatic", None)
            rows.append({"cells_per_vehicle": cells, "case": case,
                         "n_states": int(res.model.nx) if hasattr(res.model, "nx") else None,
                         "braking_distance_m": out["braking_distance_m"],
                         "max_coupler_force_kN": out["max_coupler_force_kN"],
                         "wave_speed_m_per_s": out["wave_speed_m_per_s"],
                         "solver_steps": out["solver_steps"],
                         "integration_s": out["integration_s"],
                         "integration_cpu_s": res.cpu_time,
                         "process_cpu_s": time.process_time() - cpu,
                         "load": [out["load_before"], out["load_after"]]})
            print(json.dumps(rows[-1]), flush=True)
    pp.build_train = original
    OUT.write_text(json.dumps({"machine_load_at_end": os.getloadavg()[0], "runs": rows},
                              indent=2) + "\n")


if __name__ == "__main__":
    main()
