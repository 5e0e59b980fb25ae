"""The pneumatic brake's pipe resolution (issue 22): its convergence in the cells per vehicle
and its cost.  In one process, with 1, 2 and 4 cells per vehicle (heat-transfer default, the
studies' settings): the 1+1 train's full-service and emergency runs of plot_pneumatic.py
(Table 3 distance and force, the emergency wave, the 10 kPa arrival at the first and last
wagon, the head-to-tail spread of cylinder_half_time_s; IDAS steps, integration wall and CPU
time) and the pneumatic brake's run of reference_30car.py (its five figures).  Each run's
difference from the finest (4 cells) is written beside it, and each 1+1 run's integration
time as a ratio to the calibrated brake's run of the same case in the same process (issue
22's target: at most 3x).  Measurement only; writes
benchmarks/results/pipe_cells_convergence.{json,txt}.

    PYTHONPATH=. python benchmarks/pipe_cells.py [OUT]   (OUT without suffix)

(pipe_cells.json: 1 and 2 cells at IDAS's orders up to 5, before the pneumatic brake's BDF
order 2; pipe_cells_order2.json the same at order 2, the solver default since)
"""

import os
import sys
import time

import benchmarks.plot_pneumatic as pp
import benchmarks.reference_30car as r30
from benchmarks.reporting import write_results

OUT = sys.argv[1] if len(sys.argv) > 1 else "benchmarks/results/pipe_cells_convergence"
CELLS = (1, 2, 4)
FINEST = max(CELLS)
#: the 1+1 runs' compared figures (the reference_30car ones are r30.REFERENCE's keys)
FIGURES = ("braking_distance_m", "max_coupler_force_kN", "wave_speed_m_per_s",
           "drop_first_s", "drop_last_s", "cylinder_half_spread_s")


def _spread(values):
    v = [x for x in values if x is not None]
    return max(v) - min(v)


def calibrated_run(case):
    """The calibrated brake's run of ``case``: the reference of the cost ratios."""
    out, _, res = pp.run(case, "calibrated", None)
    return {"case": case, "brake": "calibrated", "solver_steps": out["solver_steps"],
            "integration_s": out["integration_s"], "integration_cpu_s": res.cpu_time,
            "load": [out["load_before"], out["load_after"]]}


def train_run(case, cells, calibrated):
    original = pp.build_train
    pp.build_train = lambda *a, **kw: original(*a, cells_per_vehicle=cells, **kw)
    try:
        cpu = time.process_time()
        out, train, res = pp.run(case, "pneumatic", None)
    finally:
        pp.build_train = original
    drop = out["pipe_drop_time_s"]
    return {"cells_per_vehicle": cells, "case": case, "n_states": int(res.model.nx),
            **{k: out[k] for k in FIGURES[:3]},
            "drop_first_s": drop[0], "drop_last_s": drop[-1],
            "cylinder_half_spread_s": _spread(out["cylinder_half_time_s"]),
            "solver_steps": out["solver_steps"], "integration_s": out["integration_s"],
            "integration_cpu_s": res.cpu_time, "process_cpu_s": time.process_time() - cpu,
            "ratio_to_calibrated": out["integration_s"] / calibrated["integration_s"],
            "ratio_to_calibrated_cpu": res.cpu_time / calibrated["integration_cpu_s"],
            "load": [out["load_before"], out["load_after"]]}


def reference_run(cells):
    original = r30.Train
    r30.Train = lambda *a, **kw: original(*a, cells_per_vehicle=cells, **kw)
    try:
        r = r30.run("pneumatic")
    finally:
        r30.Train = original
    return {"cells_per_vehicle": cells, "case": "reference_30car",
            **{k: r[k] for k in r30.REFERENCE}, "solver_steps": r["solver_steps"],
            "integration_s": r["integration_s"], "load": r["load"]}


def differences(rows, keys):
    """Each row's difference from the finest run of its case (absolute and per cent)."""
    for r in rows:
        fine = next(f for f in rows if f["case"] == r["case"]
                    and f["cells_per_vehicle"] == FINEST)
        r["minus_finest"] = {k: r[k] - fine[k] for k in keys}
        r["minus_finest_percent"] = {k: 100 * (r[k] - fine[k]) / fine[k] for k in keys}


def report(rows, calibrated):
    lines = [f"pipe_cells ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
             f"{os.cpu_count()} cores shared; benchmarks/pipe_cells.py): each figure, and in "
             f"brackets its difference from {FINEST} cells per vehicle in per cent"]
    for case in [*pp.CASES, "reference_30car"]:
        keys = FIGURES if case in pp.CASES else tuple(r30.REFERENCE)
        lines.append(f"{case}:")
        for c in (c for c in calibrated if c["case"] == case):
            lines.append(f"  calibrated brake: {c['solver_steps']} steps, "
                         f"{c['integration_s']:.2f} s ({c['integration_cpu_s']:.2f} s CPU)")
        for r in (r for r in rows if r["case"] == case):
            figs = ", ".join(f"{k} {r[k]:.4g} ({r['minus_finest_percent'][k]:+.2f} %)"
                             for k in keys)
            cost = (f"{r['solver_steps']} steps, {r['integration_s']:.2f} s"
                    + (f" ({r['integration_cpu_s']:.2f} s CPU), {r['n_states']} states, "
                       f"{r['ratio_to_calibrated']:.2f}x the calibrated brake "
                       f"({r['ratio_to_calibrated_cpu']:.2f}x in CPU time)"
                       if "n_states" in r else "") + f", load {r['load'][0]:.2f}/"
                    f"{r['load'][1]:.2f}")
            lines.append(f"  {r['cells_per_vehicle']} cells: {figs}; {cost}")
    return lines


def main():
    calibrated = [calibrated_run(case) for case in pp.CASES]
    trains, refs = [], []
    for cells in CELLS:
        for case, cal in zip(pp.CASES, calibrated):
            trains.append(train_run(case, cells, cal))
            print(trains[-1], flush=True)
        refs.append(reference_run(cells))
        print(refs[-1], flush=True)
    differences(trains, FIGURES)
    differences(refs, tuple(r30.REFERENCE))
    rows = trains + refs
    lines = report(rows, calibrated)
    write_results(OUT, lines, {"machine_load_at_end": os.getloadavg()[0],
                               "finest_cells_per_vehicle": FINEST, "calibrated": calibrated,
                               "runs": rows})
    print("\n".join(lines))


if __name__ == "__main__":
    main()
