"""The summary alone (components.train.run.summarise) before and after its chunked pass
(issue 23), on the same states: the 212-vehicle drive (studies/consists/
shuohuang_1p1_drive.toml) integrated once for ``--t-end`` s and saved (``--states FILE``,
made if missing), then in a fresh process per version (``--before DIR``: a checkout of
the code before; this checkout) the summary of those states, three times (the later ones
with the program of its selection loaded, as a repeated run; the CPU time of the same work
scatters by 10-30 % on this shared machine), in one process (``workers`` 1), with
its CPU time and the process's peak memory (ru_maxrss) before and after it, and whether
the two versions' summaries are the same.

    PYTHONPATH=. python benchmarks/bench_summary_states.py --before DIR --states FILE \\
        [--t-end 1800] [--out benchmarks/results/bench_summary_states.txt]
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONSIST = "studies/consists/shuohuang_1p1_drive.toml"


def save_states(path, t_end):
    import numpy as np
    from ltdmodel.components.train.run import consist_train

    res = consist_train(CONSIST).simulate(t_end, dt=0.05, progress=False)
    np.savez(path, t=res.t, x=res.x, z=res.z, p=res.p)


def child(states, out):
    """In the fresh process: the summary of ``states`` three times; its lines as JSON to
    ``out``."""
    import resource
    import time

    import numpy as np

    import ltdmodel as ltd
    from ltdmodel.solvers import forked
    from ltdmodel.solvers import outputs as solver_outputs

    forked.default_workers = solver_outputs.default_workers = lambda: 1  # one process
    from ltdmodel.components.train.run import consist_train, summarise

    from ltdmodel.solvers.result import Result

    def peak():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    d = np.load(states)
    train = consist_train(str(ROOT / CONSIST))
    model = ltd.compile(train)
    runs, summary = [], None
    for _ in range(3):
        res = Result(model, d["t"], d["x"], d["z"], d["p"], stats={"nsteps": 0},
                     wall_time=0.0, build_time=0.0, options={})
        before, c0 = peak(), time.process_time()
        summary = summarise(train, res)
        runs.append({"cpu_s": time.process_time() - c0, "peak_before_MB": before,
                     "peak_after_MB": peak()})
        del res
    Path(out).write_text(json.dumps({"runs": runs, "summary": summary,
                                     "output_times": int(d["t"].size),
                                     "instructions": instructions(train, model)},
                                    default=str))


def instructions(train, model):
    """Instructions of the selection Function of each part the summary evaluates over every
    time (after merging repeats, as the numpy program runs them: ``casadi.cse``)."""
    from ltdmodel.components.train.energy import energy_output_names

    from ltdmodel.solvers.outputs import Selection
    from ltdmodel.solvers.vectorised import without_repeats

    lateral = getattr(train, "lateral", None) or {"coupler": [], "LV": []}
    parts = {"coupler forces": train.coupling_force_names(),
             "energy powers": energy_output_names(),
             "lateral coupler forces": [n for _, n in lateral["coupler"]],
             "wheel L/V": [n for _, n in lateral["LV"]],
             "brake pipes": [f"{b.name}.pipe" for b in train.brakes]}
    parts["the summary's pass"] = (parts["coupler forces"] + parts["energy powers"]
                                   + parts["lateral coupler forces"] + parts["wheel L/V"])
    out = {}
    for label, names in parts.items():
        expressions = Selection(model, names).expressions
        if expressions:
            out[label] = without_repeats(model.selection_function(expressions)).n_instructions()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before")
    ap.add_argument("--states", required=True)
    ap.add_argument("--t-end", type=float, default=1800.0)
    ap.add_argument("--out", default="benchmarks/results/bench_summary_states.txt")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(*args.child)
    if not Path(args.states).exists():
        save_states(args.states, args.t_end)
    lines, result = [], {}
    for label, cwd in (("before", Path(args.before).resolve()), ("after", ROOT)):
        out = Path(args.states).with_suffix(f".{label}.json")
        subprocess.run([sys.executable, str(Path(__file__).resolve()), "--states",
                        args.states, "--child", args.states, str(out)], cwd=cwd, check=True,
                       env=dict(os.environ, PYTHONPATH=str(cwd)))
        got = json.loads(out.read_text())
        got["load"] = os.getloadavg()
        result[label] = got
        for k, r in enumerate(got["runs"], start=1):
            lines.append(f"{label} ({cwd}), summary {k}: CPU {r['cpu_s']:.2f} s, peak memory "
                         f"{r['peak_before_MB']:.0f} -> {r['peak_after_MB']:.0f} MB "
                         f"(+{r['peak_after_MB'] - r['peak_before_MB']:.0f}); load average "
                         + " ".join(f"{x:.2f}" for x in got["load"]))
    a, b = (result[x]["summary"] for x in ("before", "after"))
    differ = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
    result["summaries_differ"] = differ
    lines.insert(0, f"bench_summary_states: {result['after']['output_times']} output times, "
                    f"{os.cpu_count()} CPUs")
    counts = result["after"].get("instructions", {})
    lines.append("instructions per output time (after merging repeats): "
                 + ", ".join(f"{k} {v:,}" for k, v in counts.items()))
    lines.append(f"summaries: {len(a)} keys, "
                 + ("the same" if not differ else "differ in " + ", ".join(differ)))
    for label in ("before", "after"):
        best = min(r["cpu_s"] for r in result[label]["runs"])
        lines.append(f"{label}: least CPU {best:.2f} s")
    print("\n".join(lines))
    Path(args.out).write_text("\n".join(lines) + "\n")
    Path(args.out).with_suffix(".json").write_text(json.dumps(
        {k: v for k, v in result.items()}, indent=2, default=str) + "\n")


if __name__ == "__main__":
    main()
