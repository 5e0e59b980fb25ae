"""The issue 22 comparison with an independent fluid-dynamics brake-pipe simulator, rerun on
this model: a 30-car, 512 m train making a full-service stop (issue 22, "Measured against an
independent fluid-dynamics brake-pipe simulator").  The issue gives the reference's figures
only, not its vehicles or valves, so the train here is the catalogue's, made as like it as
the figures allow (every choice an ASSUMPTION, written down in ``TRAIN``):

* one HXD1 and 30 C80 wagons whose length is set so that the train is 512 m long (the C80
  is 12 m; the pipe's length, and so its volume, is what the pipe's flow depends on);
* the reference's pressures are those of AAR practice: a pipe charged to 90 psi
  (620.5 kPa gauge) reduced by a full service to 64 psi (441.3 kPa, the issue's 441 kPa);
* a closed tail end (the issue's wave "speeding up towards the closed tail end"): the
  tail device does not vent in service; the single application at t = 1 s.

Each brake model is run once (the studies' tolerances) and compared with the issue's four
figures: the head's and the tail's pipe pressure 10 s after the command (441 and 560 kPa
there), when the tail's pipe first comes within 2 kPa of its final pressure (~30 s there),
the head-to-tail spread of ``cylinder_half_time_s`` (6.1 s there) and the time the 10 kPa
drop (``pipe_drop_time_s``) takes from car 2 to car 30 (2.6 s there).  Writes
docs/results/reference_30car.json; ``--write-docs`` writes docs/validation.md's table from
it (tests/components/test_reference_30car.py checks the table and the model's physics).

Run from the repository root: ``PYTHONPATH=. python benchmarks/reference_30car.py``.
"""

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from ltdmodel.components.data import catalogue as cat
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.components.train.train import Train
from ltdmodel.studies.rigs import run_braking

from benchmarks.reporting import replace_block

ROOT = Path(__file__).parents[1]
OUT = ROOT / "docs" / "results" / "reference_30car.json"
DOC = ROOT / "docs" / "validation.md"
BEGIN = "<!-- reference_30car:begin (generated: benchmarks/reference_30car.py --write-docs) -->"
END = "<!-- reference_30car:end -->"

PSI = 6894.757  # Pa
#: the train (each value an ASSUMPTION: the issue gives the reference's figures only)
TRAIN = {"wagons": 30, "length_m": 512.0, "charged_Pa": 90 * PSI, "reduction_Pa": 26 * PSI,
         "t_brake_s": 1.0, "speed_kmh": 60.0, "t_end_s": 60.0}
#: the issue's figures of the reference simulator
REFERENCE = {"head_pipe_at_10s_kPa": 441.0, "tail_pipe_at_10s_kPa": 560.0,
             "tail_settled_s": 30.0, "cylinder_half_spread_s": 6.1,
             "drop_car2_to_car30_s": 2.6}
SETTLED = 2e3  # Pa: "reaches its final pressure": within this of the run's last value


def catalogue():
    """The built-in catalogue with the C80 lengthened so that the train is 512 m long."""
    import dataclasses

    c = cat.builtin_catalogue()
    loco = c.vehicles["HXD1"].length
    wagon = dataclasses.replace(c.vehicles["C80"],
                                length=(TRAIN["length_m"] - loco) / TRAIN["wagons"])
    return dataclasses.replace(c, vehicles={**c.vehicles, "C80": wagon})


def build(brake):
    p = {"reduction": TRAIN["reduction_Pa"], "t_brake": TRAIN["t_brake_s"],
         "stick_damping": 3e6}
    if brake == "pneumatic":  # the calibrated law works in reductions, not pressures
        p["pipe_pressure"] = TRAIN["charged_Pa"]
    return Train("reference_30car", ["HXD1"] + ["C80"] * TRAIN["wagons"], gear="wedge",
                 v0=TRAIN["speed_kmh"] / 3.6, params=p, catalogue=catalogue(), brake=brake)


def pipe(train, res, brake):
    """The brake pipe's pressure (Pa gauge) at the first and the last wagon's valve."""
    out = []
    for b in (train.brakes[0], train.brakes[-1]):
        if f"{b.name}.pipe" in res:
            out.append(np.asarray(res[f"{b.name}.pipe"]))
        else:  # the calibrated brake's single application: its local reduction
            out.append(TRAIN["charged_Pa"] - np.asarray(res[f"{b.name}.reduction"]))
    return out


def run(brake):
    train = build(brake)
    load0 = os.getloadavg()[0]
    _, res, compile_s = run_braking(train, t_end=TRAIN["t_end_s"], dt=0.05)
    keys = brake_timing(train, res)
    t, t0 = res.t, TRAIN["t_brake_s"]
    head, tail = pipe(train, res, brake)
    settled = np.flatnonzero(np.abs(tail - tail[-1]) > SETTLED)
    half = [h for h in keys["cylinder_half_time_s"] if h is not None]
    drop = keys["pipe_drop_time_s"]
    return {"brake": brake, "n_vehicles": train.n_vehicles, "length_m": train.length,
            "head_pipe_at_10s_kPa": float(np.interp(t0 + 10.0, t, head)) / 1e3,
            "tail_pipe_at_10s_kPa": float(np.interp(t0 + 10.0, t, tail)) / 1e3,
            "head_pipe_final_kPa": float(head[-1]) / 1e3,
            "tail_pipe_final_kPa": float(tail[-1]) / 1e3,
            "tail_settled_s": float(t[settled[-1] + 1] - t0) if settled.size else 0.0,
            "cylinder_half_spread_s": max(half) - min(half),
            "drop_car2_to_car30_s": drop[-1] - drop[1],
            **keys, "integration_s": res.wall_time, "solver_steps": int(res.stats["nsteps"]),
            "compile_s": compile_s, "load": [load0, os.getloadavg()[0]]}


ROWS = (("head's pipe 10 s after the command (kPa)", "head_pipe_at_10s_kPa", "{:.0f}"),
        ("tail's pipe 10 s after the command (kPa)", "tail_pipe_at_10s_kPa", "{:.0f}"),
        ("tail's pipe within 2 kPa of its final pressure (s after the command)",
         "tail_settled_s", "{:.1f}"),
        ("head-to-tail spread of cylinder_half_time_s (s)", "cylinder_half_spread_s",
         "{:.1f}"),
        ("10 kPa drop from car 2 to car 30 (s)", "drop_car2_to_car30_s", "{:.1f}"))


def render(results):
    lines = ["| 30 cars, 512 m, full service | reference simulator (issue 22) | calibrated "
             "brake | pneumatic brake |", "|---|---|---|---|"]
    for label, key, fmt in ROWS:
        lines.append(f"| {label} | {fmt.format(REFERENCE[key])} | "
                     f"{fmt.format(results['calibrated'][key])} | "
                     f"{fmt.format(results['pneumatic'][key])} |")
    return "\n".join(lines)


def write_docs():
    replace_block(DOC, BEGIN, END, render(json.loads(OUT.read_text())))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write-docs", action="store_true",
                    help="only write docs/validation.md's table from the committed JSON")
    a = ap.parse_args()
    if a.write_docs:
        write_docs()
        return
    results = {"train": TRAIN, "reference": REFERENCE,
               "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    for brake in ("calibrated", "pneumatic"):
        results[brake] = run(brake)
        r = results[brake]
        print(brake, {k: r[k] for k in REFERENCE}, f"{r['solver_steps']} steps, "
              f"{r['integration_s']:.1f} s", flush=True)
    OUT.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
