"""What the switch to one pipe cell per vehicle moved (issue 22's cost session): each
validated pneumatic figure of docs/validation.md in the two-cell runs (the result files at
commit ``BEFORE``, the last with two cells per vehicle) and in today's committed one-cell
runs, beside its reference where it has one (Table 3's experiment, the 30-car simulator's
figures).  No run: reads the committed files (``git show`` for the two-cell ones).

    PYTHONPATH=. python benchmarks/pipe_cells_switch.py   (writes
    benchmarks/results/pipe_cells_switch.json)
    PYTHONPATH=. python benchmarks/pipe_cells_switch.py --write-docs   (docs/validation.md's
    table from that JSON; tests/docs/test_quoted_results.py checks both)
"""

import argparse
import json
import subprocess
from pathlib import Path

from benchmarks.reporting import replace_block

ROOT = Path(__file__).parents[1]
OUT = ROOT / "benchmarks" / "results" / "pipe_cells_switch.json"
DOC = ROOT / "docs" / "validation.md"
BEGIN = "<!-- pipe_cells_switch:begin (generated: benchmarks/pipe_cells_switch.py --write-docs) -->"
END = "<!-- pipe_cells_switch:end -->"
#: the last commit whose pneumatic results are of two cells per vehicle
BEFORE = "2c6a8a9"
RESULTS = "docs/results/"


def _wagon108(run):
    return max(run["max_coupler_force_kN_wagon108"], -run["min_coupler_force_kN_wagon108"])


#: (label, file, path to the run in the file, its quantity, format); a quantity is a key or a
#: function of the run
FIGURES = (
    ("full service: distance (m)", "pneumatic_brake.json", ("full-service", "pneumatic"),
     "braking_distance_m", "{:.1f}"),
    ("full service: time (s)", "pneumatic_brake.json", ("full-service", "pneumatic"),
     "braking_time_s", "{:.2f}"),
    ("full service: largest force (kN)", "pneumatic_brake.json", ("full-service", "pneumatic"),
     "max_coupler_force_kN", "{:.1f}"),
    ("full service: wagon of the largest force", "pneumatic_brake.json",
     ("full-service", "pneumatic"), "max_force_wagon", "{}"),
    ("full service: service wave, front half (m/s)", "pneumatic_brake.json",
     ("full-service", "pneumatic"), "wave_speed_m_per_s", "{:.1f}"),
    ("emergency: distance (m)", "pneumatic_brake.json", ("emergency", "pneumatic"),
     "braking_distance_m", "{:.1f}"),
    ("emergency: largest force (kN)", "pneumatic_brake.json", ("emergency", "pneumatic"),
     "max_coupler_force_kN", "{:.1f}"),
    ("emergency: wave (m/s)", "pneumatic_brake.json", ("emergency", "pneumatic"),
     "wave_speed_m_per_s", "{:.1f}"),
    ("isothermal pipe: full-service largest force (kN)", "pneumatic_brake_polytropic.json",
     ("full-service", "pneumatic"), "max_coupler_force_kN", "{:.1f}"),
    ("isothermal pipe: emergency wave (m/s)", "pneumatic_brake_polytropic.json",
     ("emergency", "pneumatic"), "wave_speed_m_per_s", "{:.1f}"),
    ("adiabatic pipe: emergency wave (m/s)", "pneumatic_brake_adiabatic.json",
     ("emergency", "pneumatic"), "wave_speed_m_per_s", "{:.1f}"),
    ("lookup gears: distance (m)", "full_braking_lookup_pneumatic.json", (),
     "braking_distance_m", "{:.1f}"),
    ("lookup gears: largest force (kN)", "full_braking_lookup_pneumatic.json", (),
     "max_coupler_force_kN", "{:.1f}"),
    ("lookup gears: wagon of the largest force", "full_braking_lookup_pneumatic.json", (),
     "max_force_wagon", "{}"),
    ("cycle braking: largest force of wagon 108 (kN)", "cycle_braking_wedge_pneumatic.json",
     (), _wagon108, "{:.1f}"),
    ("descent: tail at the bottom (s)", "descent_cycle_braking_wedge_pneumatic.json", (),
     "tail_at_bottom_time_s", "{:.1f}"),
    ("descent: final speed (km/h)", "descent_cycle_braking_wedge_pneumatic.json", (),
     "final_speed_kmh", "{:.2f}"),
    ("30 cars: tail's pipe 10 s after the command (kPa)", "reference_30car.json",
     ("pneumatic",), "tail_pipe_at_10s_kPa", "{:.1f}"),
    ("30 cars: spread of cylinder_half_time_s (s)", "reference_30car.json", ("pneumatic",),
     "cylinder_half_spread_s", "{:.2f}"),
    ("30 cars: 10 kPa drop from car 2 to car 30 (s)", "reference_30car.json",
     ("pneumatic",), "drop_car2_to_car30_s", "{:.2f}"),
)


def reference(label):
    """The figure's reference: Table 3's experiment, the 30-car simulator's figure, or None."""
    from ltdmodel.studies.full_braking import PAPER

    import benchmarks.reference_30car as r30

    exp = PAPER["experiment"]
    table3 = {"full service: distance (m)": "braking_distance_m",
              "full service: time (s)": "braking_time_s",
              "full service: largest force (kN)": "max_coupler_force_kN",
              "full service: wagon of the largest force": "max_force_wagon",
              "lookup gears: distance (m)": "braking_distance_m",
              "lookup gears: largest force (kN)": "max_coupler_force_kN",
              "lookup gears: wagon of the largest force": "max_force_wagon"}
    thirty = {"30 cars: tail's pipe 10 s after the command (kPa)": "tail_pipe_at_10s_kPa",
              "30 cars: spread of cylinder_half_time_s (s)": "cylinder_half_spread_s",
              "30 cars: 10 kPa drop from car 2 to car 30 (s)": "drop_car2_to_car30_s"}
    if label in table3:
        return exp[table3[label]]
    return r30.REFERENCE.get(thirty.get(label))


def value(data, path, quantity):
    for key in path:
        data = data[key]
    return quantity(data) if callable(quantity) else data[quantity]


def figures(read):
    """{label: value} of the files ``read(name)`` gives (their parsed JSON)."""
    files = {}
    out = {}
    for label, name, path, quantity, _ in FIGURES:
        files.setdefault(name, read(name))
        out[label] = value(files[name], path, quantity)
    return out


def current(name):
    return json.loads((ROOT / RESULTS / name).read_text())


def before(name):
    return json.loads(subprocess.run(["git", "show", f"{BEFORE}:{RESULTS}{name}"], cwd=ROOT,
                                     check=True, capture_output=True, text=True).stdout)


def render(data):
    lines = ["| figure | reference | two cells per vehicle | one cell (now) | change |",
             "|---|---|---|---|---|"]
    for label, *_, fmt in FIGURES:
        two, one, ref = data["two_cells"][label], data["one_cell"][label], reference(label)
        change = ("-" if isinstance(two, int) else f"{100 * (one / two - 1):+.2f} %")
        lines.append(f"| {label} | {'-' if ref is None else fmt.format(ref)} | "
                     f"{fmt.format(two)} | {fmt.format(one)} | {change} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write-docs", action="store_true",
                    help="only write docs/validation.md's table from the committed JSON")
    a = ap.parse_args()
    if a.write_docs:
        replace_block(DOC, BEGIN, END, render(json.loads(OUT.read_text())))
        return
    data = {"before_commit": BEFORE, "two_cells": figures(before), "one_cell": figures(current)}
    OUT.write_text(json.dumps(data, indent=1) + "\n")
    print(render(data))


if __name__ == "__main__":
    main()
