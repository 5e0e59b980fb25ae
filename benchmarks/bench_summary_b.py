"""Case (b) of bench_outputs.py before and after the summary's chunked pass (issue 23):
``ltd simulate studies/consists/shuohuang_1p1_drive.toml --t-end T --csv --json`` with the
figures, each run in a process of its own (peak memory: its ``os.wait4`` ru_maxrss, times
from its JSON summary, CPU time: its user + system time, the steadier measure on a shared
machine: the two versions integrate the same steps), on the code of ``--before DIR`` (a
checkout before the change) and of this checkout, alternately, in one run; and whether
the two summaries are the same (every key but the run times and the paths).

    PYTHONPATH=. python benchmarks/bench_summary_b.py --before DIR [--t-end 1800] \\
        [--repeat 1] [--out benchmarks/results/bench_summary_b.txt]
"""

import argparse
import json
import os
import resource
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_outputs as bo  # noqa: E402 - its simulate, report and output lines

#: keys that differ between two runs of the same model (times, files)
VOLATILE = {"build_time_s", "integration_time_s", "postprocess_time_s", "total_time_s",
            "peak_memory_MB", "wall_time_s", "compile_time_s", "figures", "csv", "consist"}


def _cpu():
    """CPU time (s) of this process's finished children so far (each run: the difference)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="a checkout of the code before")
    ap.add_argument("--t-end", type=float, default=1800.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--out", default="benchmarks/results/bench_summary_b.txt")
    args = ap.parse_args()
    bo.say(f"bench_summary_b: {os.cpu_count()} CPUs, {bo.load()}, python "
           f"{sys.version.split()[0]}")
    runs, summaries = {"before": [], "after": []}, {}
    for r in range(args.repeat):
        for label, cwd in (("before", Path(args.before).resolve()), ("after", bo.ROOT)):
            with tempfile.TemporaryDirectory() as tmp:
                cpu = _cpu()
                summary, wall, peak, csv_mb = bo.simulate(cwd, bo.B, args.t_end, tmp)
                cpu = _cpu() - cpu
            runs[label].append(bo.report(f"(b) {label} ({cwd}), run {r + 1}", summary, wall,
                                         peak, csv_mb))
            runs[label][-1]["process_cpu_s"] = cpu
            bo.say(f"  process CPU time (user + system, its children included) {cpu:.2f} s")
            summaries[label] = summary
    a, b = ({k: v for k, v in summaries[x].items() if k not in VOLATILE}
            for x in ("before", "after"))
    differ = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
    same = "the same" if not differ else "differ in " + ", ".join(differ)
    bo.say(f"summaries: {len(a)} keys besides the run times and paths, {same}")
    for label, rs in runs.items():
        best = min(rs, key=lambda x: x["process_peak_MB"])
        fast = best["total_time_s"] <= 3 * best["integration_time_s"]
        small = best["process_peak_MB"] <= 1500
        bo.say(f"{label}: peak {best['process_peak_MB']:.0f} MB, process CPU "
               f"{best['process_cpu_s']:.2f} s, postprocess "
               f"{best['postprocess_time_s']:.2f} s, integration "
               f"{best['integration_time_s']:.2f} s, total {best['total_time_s']:.2f} s "
               f"(<= 3 x integration: {'met' if fast else 'NOT met'}; peak <= 1,500 MB: "
               f"{'met' if small else 'NOT met'})")
    out = Path(args.out)
    out.write_text("\n".join(bo.LINES) + "\n")
    out.with_suffix(".json").write_text(json.dumps(
        {"t_end_s": args.t_end, "runs": runs, "summaries_differ": differ}, indent=2) + "\n")


if __name__ == "__main__":
    main()
