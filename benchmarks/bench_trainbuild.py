"""The train's construction and the library key, before and after the component
instances of issue 23 (ltdmodel.modelling.instances, the key from the grouped DAE):
each build in a fresh process, the old code (``--base``, a commit read with ``git
archive``) and this tree alternately, ``--repeat`` times, the fastest kept.

    PYTHONPATH=. python benchmarks/bench_trainbuild.py [--cases 212-wedge 212-lookup
        848-wedge] [--repeat 3] [--base fbe6c5f] [--out benchmarks/results/trainbuild7]

Each run also hashes its model's serialised flat residual and observables (outside the
clocks): the same digest before and after is the same model, byte for byte.  Phases, as
bench_build.py clocks them: ``train`` (build_train), ``passes`` (flatten to
assemble), ``key`` (library.grouped_key) and ``grouping`` (the grouped DAE, after the
key: the new key runs the grouping pass itself, so compare ``key + grouping``); wall
and CPU seconds of each, and the load average at each run's start.  The kernels'
probe record is on disk for every run (one warm-up build), so the key phase is not a
gcc probe.  Writes OUT.txt and OUT.json.  Not a test.
"""

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "trainbuild7"
CASES = {"212-wedge": ("wedge", None, 2), "212-lookup": ("lookup", None, 2),
         "848-wedge": ("wedge", 840, 8)}
PHASES = ("train", "passes", "key", "grouping")


def one(case):
    """In this process: the phases of ``case`` (wall s, CPU s)."""
    from ltdmodel.studies.rigs import build_train

    from ltdmodel.codegen import library
    from ltdmodel.compiler import PASSES, Compilation

    gear, wagons, locos = CASES[case]
    wall, cpu = {}, {}

    def clock(name, fn):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall[name] = wall.get(name, 0.0) + time.perf_counter() - t0
        cpu[name] = cpu.get(name, 0.0) + time.process_time() - c0
        return out

    train = clock("train", lambda: build_train(gear, wagons, locomotives=locos))
    c = Compilation(train)
    for _, run in PASSES:
        clock("passes", lambda run=run: run(c))
    key = clock("key", lambda: library.grouped_key(c.model))
    clock("grouping", lambda: c.model.grouped)
    m = c.model  # the same model before and after: its serialisations (not clocked)
    model = hashlib.sha256(m.residual_function().serialize().encode()
                           + m.observable_function().serialize().encode()).hexdigest()[:16]
    return {"wall": wall, "cpu": cpu, "key": key, "model": model, "states": m.nx}


def run_one(tree, case, cache):
    env = dict(os.environ, PYTHONPATH=str(tree), LTDMODEL_CACHE=str(cache))
    out = subprocess.run([sys.executable, __file__, "--one", case], env=env, cwd=tree,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(results):
    """The markdown table of docs/architecture.md ("Instances") from the results."""
    rows = ["| case | train before (s CPU) | after | key + grouping before | after | "
            "same model | load |", "|---|---|---|---|---|---|---|"]
    for case, r in results["summary"].items():
        b, a = r["best"]["before"]["cpu"], r["best"]["after"]["cpu"]
        rows.append(f"| {case} | {b['train']:.2f} | {a['train']:.2f} | "
                    f"{b['key'] + b['grouping']:.2f} | {a['key'] + a['grouping']:.2f} | "
                    f"{'yes' if r['same_model'] else 'NO'} | "
                    f"{min(r['loads']):.1f}-{max(r['loads']):.1f} |")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=tuple(CASES))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--base", default="fbe6c5f")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one)))
        return
    results = {"base": args.base, "head": subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
        check=True).stdout.strip(), "cases": {}}
    from benchmarks.reporting import base_tree  # here: a child runs this file on the base tree

    with tempfile.TemporaryDirectory() as tmp:
        trees = {"before": base_tree(args.base, tmp), "after": ROOT}
        cache = Path(tmp) / "cache"
        run_one(ROOT, "212-lookup", cache)  # the kernels' probe record, once
        for case in args.cases:
            runs = {"before": [], "after": []}
            for _ in range(args.repeat):
                for label, tree in trees.items():
                    load = os.getloadavg()
                    r = run_one(tree, case, cache)
                    r["load"] = [round(x, 2) for x in load]
                    runs[label].append(r)
                    print(case, label, {p: round(r["cpu"][p], 3) for p in PHASES},
                          "load", r["load"][0], flush=True)
            results["cases"][case] = runs
    lines = [f"bench_trainbuild: train construction and library key, {args.base} (before) "
             f"against {results['head']} (after), each build in a fresh process, "
             f"fastest of {args.repeat} ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
             "; 2 shared cores)", "",
             f"{'case':11s} {'':6s} " + " ".join(f"{p + ' cpu':>13s} {'wall':>6s}"
                                                 for p in PHASES)
             + f" {'key+grouping cpu':>17s} {'load':>10s}"]
    summary = {}
    for case, runs in results["cases"].items():
        best = {}
        for label, rs in runs.items():
            best[label] = {k: {p: min(r[k][p] for r in rs) for p in PHASES}
                           for k in ("wall", "cpu")}
            b = best[label]
            kg = b["cpu"]["key"] + b["cpu"]["grouping"]
            loads = [r["load"][0] for r in rs]
            lines.append(f"{case:11s} {label:6s} " + " ".join(
                f"{b['cpu'][p]:13.3f} {b['wall'][p]:6.3f}" for p in PHASES)
                + f" {kg:17.3f} {min(loads):4.2f}-{max(loads):4.2f}")
        keys = {label: {r["key"] for r in rs} for label, rs in runs.items()}
        models = {label: {r["model"] for r in rs} for label, rs in runs.items()}
        summary[case] = {
            "train_cpu_ratio": best["after"]["cpu"]["train"] / best["before"]["cpu"]["train"],
            "key_grouping_cpu_ratio": (best["after"]["cpu"]["key"]
                                       + best["after"]["cpu"]["grouping"])
            / (best["before"]["cpu"]["key"] + best["before"]["cpu"]["grouping"]),
            "best": best, "keys": {k: sorted(v) for k, v in keys.items()},
            "loads": [r["load"][0] for rs in runs.values() for r in rs],
            "same_model": models["before"] == models["after"] and len(models["after"]) == 1}
        lines.append(f"{'':11s} after/before: train x{summary[case]['train_cpu_ratio']:.2f}"
                     f", key + grouping x{summary[case]['key_grouping_cpu_ratio']:.2f} "
                     "(CPU)")
    results["summary"] = summary
    lines += ["", table(results)]
    print("\n".join(lines))
    # imported here, not at the top: the children run this file with another tree on
    # PYTHONPATH, which need not have it
    from benchmarks.reporting import write_results

    write_results(args.out, lines, results)


if __name__ == "__main__":
    main()
