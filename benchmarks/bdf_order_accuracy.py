"""The pneumatic brake's validated runs at IDAS's BDF orders 5 and 2 against a reference
integrated at a 100x tighter tolerance: which order is nearer the converged answer.

Usage: PYTHONPATH=. python benchmarks/bdf_order_accuracy.py [--cases emergency,full-service]
       [--pipe-thermal LAW] [--out benchmarks/results/bdf_order_accuracy]

Each case (benchmarks/plot_pneumatic.build: the 212-vehicle 1+1 train, wedge gear, the
heat-transfer pipe) is compiled once and run on the validated 50 ms grid:

* ``order 5``: the studies' settings (studies.rigs.TOLERANCES: the validated tolerances and
  IDAS's first step, 1e-4 s), IDAS's default maximum order 5;
* ``order 2``: the same with ``max_multistep_order`` 2;
* ``reference``: reltol and abstol 100x tighter, order 5 (and ``reference order 2``, the
  same at order 2, to show the reference does not depend on the order).

Reported per run: braking distance, largest coupler force and its vehicle, the spread of
the cylinders' 50 % times (``cylinder_half_time_s``, head to tail), the emergency wave speed
(plot_pneumatic.wave_speed), steps and CPU time, and each quantity's difference from the
reference.  ``--write-docs`` writes docs/validation.md's table (between its
``bdf_order_accuracy`` markers) from the committed JSON files, this script's default run and
``--pipe-thermal polytropic --cases full-service --out ..._polytropic`` (the isothermal gas),
without running anything; tests/docs/test_quoted_results.py checks it.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
import plot_pneumatic  # noqa: E402
from ltdmodel.components.train.outputs import brake_timing  # noqa: E402
from ltdmodel.studies.rigs import TOLERANCES, analyse  # noqa: E402

import ltdmodel as ltd  # noqa: E402
from benchmarks.reporting import replace_block  # noqa: E402

DT = 0.05  # s: the validated runs' grid
TIGHTER = 100.0


def settings():
    """The studies' settings (studies.rigs.TOLERANCES: the train tolerances and IDAS's first
    step) at orders 5 and 2, and the reference: reltol and abstol TIGHTER times smaller."""
    tight = {**TOLERANCES, "reltol": TOLERANCES["reltol"] / TIGHTER,
             "abstol": TOLERANCES["abstol"] / TIGHTER}
    return {"order 5": {**TOLERANCES, "max_multistep_order": 5},
            "order 2": {**TOLERANCES, "max_multistep_order": 2},
            "reference": {**tight, "max_multistep_order": 5},
            "reference order 2": {**tight, "max_multistep_order": 2}}


def one(case, train, model, t_end, label, opts):
    t = np.linspace(0.0, t_end, int(round(t_end / DT)) + 1)
    c0 = time.process_time()
    res = ltd.simulate(model, t, progress=False, **opts)
    cpu = time.process_time() - c0
    a = analyse(train, res, t_cmd=0.0)
    keys = brake_timing(train, res)
    half = [h for h in keys["cylinder_half_time_s"] if h is not None]
    lag = res.param("slave_lag") if "slave_lag" in model.parameter_names else 1e9
    return {"case": case, "run": label, "options": opts,
            "braking_distance_m": a["braking_distance_m"],
            "max_coupler_force_kN": a["max_coupler_force_kN"],
            "max_force_vehicle": a["max_force_vehicle"],
            "cylinder_half_spread_s": max(half) - min(half),
            "wave_speed_m_per_s": plot_pneumatic.wave_speed(train, keys["pipe_drop_time_s"],
                                                            lag),
            "steps": int(res.stats["nsteps"]), "cpu_s": cpu, "load": os.getloadavg()[0]}


ROOT = Path(__file__).parents[1]
OUT = ROOT / "benchmarks" / "results" / "bdf_order_accuracy"
FILES = (OUT.with_suffix(".json"), OUT.with_name(OUT.name + "_polytropic.json"))
DOC = ROOT / "docs" / "validation.md"
BEGIN = ("<!-- bdf_order_accuracy:begin (generated: benchmarks/bdf_order_accuracy.py "
         "--write-docs) -->")
END = "<!-- bdf_order_accuracy:end -->"

QUANTITIES = ("braking_distance_m", "max_coupler_force_kN", "cylinder_half_spread_s",
              "wave_speed_m_per_s")


def render(files=FILES):
    """docs/validation.md's table of the committed runs (each file's rows, reference first)."""
    lines = ["| case (pipe law) | run | steps | CPU (s) | distance (m) | largest force (kN, "
             "vehicle) | cylinders' 50 % spread (s) |", "|---|---|---|---|---|---|---|"]
    for path in files:
        d = json.loads(path.read_text())
        law = d.get("pipe_thermal") or "heat-transfer"
        law = "isothermal" if law == "polytropic" else law
        for r in sorted(d["rows"], key=lambda r: (r["case"], r["run"] != "reference")):
            def cell(q, fmt, r=r):
                value = fmt.format(r[q])
                return value if r["run"] == "reference" else f"{value} ({r['error'][q]:+.3g})"
            lines.append(
                f"| {r['case']} ({law}) | {r['run']} | {r['steps']:,} | {r['cpu_s']:.1f} | "
                f"{cell('braking_distance_m', '{:.2f}')} | "
                f"{cell('max_coupler_force_kN', '{:.1f}')}, {r['max_force_vehicle']} | "
                f"{cell('cylinder_half_spread_s', '{:.3f}')} |")
    return "\n".join(lines)


def write_docs():
    replace_block(DOC, BEGIN, END, render())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="emergency,full-service")
    ap.add_argument("--pipe-thermal", default=None,
                    help="the pipe's thermal law (default the train's, heat-transfer)")
    ap.add_argument("--out", default="benchmarks/results/bdf_order_accuracy")
    ap.add_argument("--write-docs", action="store_true",
                    help="only write docs/validation.md's table from the committed JSON")
    a = ap.parse_args()
    if a.write_docs:
        write_docs()
        return
    lines = [f"bdf_order_accuracy ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
             f"load {os.getloadavg()[0]:.2f} at the start): the validated pneumatic runs at "
             f"BDF order 5 and 2 against a reference at {TIGHTER:g}x tighter tolerances"
             + (f", pipe {a.pipe_thermal}" if a.pipe_thermal else "")]
    rows = []
    for case in a.cases.split(","):
        train, t_end = plot_pneumatic.build(case, "pneumatic", None, a.pipe_thermal)
        model = ltd.compile(train)
        runs = {label: one(case, train, model, t_end, label, opts)
                for label, opts in settings().items()}
        ref = runs["reference"]
        for label, r in runs.items():
            r["error"] = {q: (None if r[q] is None or ref[q] is None else r[q] - ref[q])
                          for q in QUANTITIES}
            rows.append(r)
            lines.append(
                f"{case:12s} {label:18s} distance {r['braking_distance_m']:8.3f} m "
                f"({r['error']['braking_distance_m']:+.3f}), force "
                f"{r['max_coupler_force_kN']:7.1f} kN ({r['error']['max_coupler_force_kN']:+.1f};"
                f" vehicle {r['max_force_vehicle']}), 50 % spread "
                f"{r['cylinder_half_spread_s']:6.3f} s "
                f"({r['error']['cylinder_half_spread_s']:+.3f}), wave "
                + ("-" if r["wave_speed_m_per_s"] is None else
                   f"{r['wave_speed_m_per_s']:.1f} m/s") +
                f"; {r['steps']:,} steps, CPU {r['cpu_s']:.1f} s, load {r['load']:.2f}")
            print(lines[-1], flush=True)
    Path(a.out + ".json").write_text(json.dumps({"rows": rows, "tighter": TIGHTER,
                                                 "pipe_thermal": a.pipe_thermal},
                                                indent=1) + "\n")
    Path(a.out + ".txt").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
