"""The sample consists of studies/consists/, run by ``ltd simulate`` with each brake model:
what the pneumatic brake, the default of a consist file that names no brake model, costs
and changes on them (issue 22: "ltd simulate defaults to the pneumatic brake once it
validates"; docs/user-guide.md, "Which brake a consist file gets").

Each run is its own process (``ltd simulate CONSIST --t-end T --brake B --json
--no-plots``, the catalogue's data, the kernel store warm from the first run of a brake
model); recorded: the summary's forces, distance, steps and run times, and the process's
peak memory.  Measurement only; docs/validation.md ("The default of ltd simulate") quotes
benchmarks/results/pneumatic_default_samples.json.

Usage: PYTHONPATH=. python benchmarks/pneumatic_default_samples.py  (``--write-docs``: only
the table of docs/validation.md from the committed JSON; tests/docs/test_quoted_results.py
checks it)
"""

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.reporting import replace_block

ROOT = Path(__file__).parents[1]
OUT = ROOT / "benchmarks" / "results" / "pneumatic_default_samples.json"
#: consist (studies/consists/NAME.toml) and the length of its run (s, its file's comment)
SAMPLES = (("freight_30", 1100.0), ("dp_2p100p1p100", 300.0), ("real_train", 480.0),
           ("shuohuang_1p1_drive", 1800.0))
KEYS = ("brake_model", "n_vehicles", "max_draft_kN", "max_buff_kN", "distance_m",
        "solver_steps", "build_time_s", "integration_time_s", "postprocess_time_s",
        "total_time_s", "peak_memory_MB")


DOC = ROOT / "docs" / "validation.md"
BEGIN = ("<!-- pneumatic_default_samples:begin (generated: benchmarks/pneumatic_default_samples.py"
         " --write-docs) -->")
END = "<!-- pneumatic_default_samples:end -->"


def render(data):
    """docs/validation.md's table: per consist, each brake model's results and costs."""
    rows = {(r["consist"], r["brake"]): r for r in data["rows"]}
    lines = ["| consist (run) | brake | distance (m) | largest draft / buff (kN) | IDAS steps | "
             "build / integration (s) | peak memory (MB) |", "|---|---|---|---|---|---|---|"]
    for name, t_end in SAMPLES:
        for brake in ("calibrated", "pneumatic"):
            r = rows[(name, brake)]
            lines.append(f"| {name} ({t_end:,.0f} s) | {brake} | {r['distance_m']:,.0f} | "
                         f"{r['max_draft_kN']:,.0f} / {r['max_buff_kN']:,.0f} | "
                         f"{r['solver_steps']:,} | {r['build_time_s']:.1f} / "
                         f"{r['integration_time_s']:.1f} | {r['peak_memory_MB']:,.0f} |")
    return "\n".join(lines)


def write_docs():
    replace_block(DOC, BEGIN, END, render(json.loads(OUT.read_text())))


def one(name, t_end, brake):
    cmd = [sys.executable, "-m", "ltdmodel.cli", "simulate",
           str(ROOT / "studies" / "consists" / f"{name}.toml"), "--t-end", f"{t_end:g}",
           "--brake", brake, "--json", "--no-plots"]
    load0 = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    row = {"consist": name, "t_end_s": t_end, "brake": brake, "status": done.returncode,
           "load": [load0, os.getloadavg()[0]],
           "children_peak_MB": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
           if resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss > before else None}
    if done.returncode == 0:
        summary = json.loads(done.stdout)
        row.update({k: summary.get(k) for k in KEYS})
    else:
        row["error"] = done.stderr.strip().splitlines()[-1:]
    return row


def main():
    if sys.argv[1:] == ["--write-docs"]:
        write_docs()
        return
    rows = []
    for name, t_end in SAMPLES:
        for brake in ("calibrated", "pneumatic"):
            rows.append(one(name, t_end, brake))
            r = rows[-1]
            print(json.dumps({k: r.get(k) for k in ("consist", "brake", "status",
                                                     "integration_time_s", "build_time_s",
                                                     "peak_memory_MB", "load")}), flush=True)
    OUT.write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                               "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
