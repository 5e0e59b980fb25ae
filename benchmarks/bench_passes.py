"""The compile passes of a cold build by phase (issue 23): flatten, connect, aliases,
definitions, structure, assemble and the grouping pass, in the tree of a commit (read from
git: the base) and in this tree, alternating, each build in a fresh process.

    PYTHONPATH=. python benchmarks/bench_passes.py --against REV [--cases 212-wedge
        212-lookup 848-wedge] [--rounds 2] [--collector paused running]
        [--out benchmarks/results/bench_passes]

``--collector``: "paused" runs the passes as compile() and ``ltd run`` do, with Python's
cyclic garbage collector paused (ltdmodel.modelling.collection); "running" as a caller
running the passes one by one does (bench_build.py's phases), the collector then
collecting during them what the train's construction allocated while it was paused (its
time is reported).  Both by default; the paused rows are what a build costs.

Each process builds the train (bench_build.py's cases), then times every pass (CPU time
of the process and wall time) and hashes what they made: the flat residual's and the
observables' serialisations (what the library key hashes), their values at the model's
start and at three random points (every byte), and the grouped DAE (every template's
serialisation, gathers, levels, indices, constants; tests/compiler/test_grouping_pass.py's
``grouped_digest``), so the rows also say whether both trees built the same model; and
the time Python's cyclic garbage collector spent in each pass (``gc.callbacks``).  The
machine is shared (2 cores): every row prints the load at its start; read the base and
this tree of one round against each other, CPU time first.  Writes ``OUT.txt`` and
``OUT.json``.  Not a test.
"""

import argparse
import gc
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "bench_passes"
#: case -> (gear, wagons or None for the consist's 210, locomotives): bench_build.py's
CASES = {"212-wedge": ("wedge", None, 2), "212-lookup": ("lookup", None, 2),
         "848-wedge": ("wedge", 840, 8)}
PHASES = ("flatten", "connect", "aliases", "definitions", "structure", "assemble",
          "grouping")
#: the passes this work is about (issue 23: 1.08 s at 212, 4.78 s at 848 before)
OURS = ("aliases", "definitions", "structure", "assemble", "grouping")
#: compile()'s passes (ltdmodel.compiler.PASSES: all but the grouping pass)
COMPILE = PHASES[:-1]
COLLECTORS = ("paused", "running")


def load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _digest(text):
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def one(case, collector="running"):
    """In this process (the tree on PYTHONPATH): the passes of ``case`` timed (the
    collector ``collector``: paused as compile() pauses it, or running), and the digests
    of what they made."""
    from contextlib import nullcontext

    from ltdmodel.studies.rigs import build_train

    from ltdmodel.compiler import PASSES, Compilation
    from ltdmodel.modelling.collection import collection_paused

    gear, wagons, locos = CASES[case]
    c = Compilation(build_train(gear, wagons, locomotives=locos))
    cpu, wall, collected = {}, {}, {}
    start, spent, full = [0.0], [0.0], [0]

    def collecting(phase, info):  # the cyclic garbage collector's time (wall)
        if phase == "start":
            start[0] = time.perf_counter()
        else:
            spent[0] += time.perf_counter() - start[0]
            full[0] += info["generation"] == 2

    gc.callbacks.append(collecting)

    def clock(name, fn):
        spent[0], full[0] = 0.0, 0
        t0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu[name], wall[name] = time.process_time() - t0, time.perf_counter() - w0
        collected[name] = {"s": spent[0], "full": full[0]}

    with collection_paused() if collector == "paused" else nullcontext():
        for name, run in PASSES:
            clock(name, lambda run=run: run(c))
        m = c.model
        clock("grouping", lambda: m.grouped)
    g = m.grouped
    grouped = _digest(repr((
        [(x.name, x.template.serialize(), x.owners, x.gather.tolist(), x.base, x.level)
         for x in g.groups],
        g.levels, g.ode_index.tolist(), g.alg_index.tolist(), g.n_work,
        g.constants.tobytes().hex())))
    rng = np.random.default_rng(3)
    values = hashlib.sha256()
    for f in (m.residual_function(), m.observable_function()):
        points = [[m.state_start, m.alg_start, m.parameter_vector(), 0.0]] + [
            [rng.normal(size=f.size1_in(i)) * 10 for i in range(f.n_in())] for _ in range(3)]
        for args in points:
            for v in f.call(args):
                values.update(np.asarray(v, dtype=float).tobytes())
    gc.callbacks.remove(collecting)
    return {"cpu": cpu, "wall": wall, "gc": collected, "states": m.nx,
            "residual": _digest(m.residual_function().serialize()),
            "observables": _digest(m.observable_function().serialize()),
            "values": values.hexdigest()[:16], "grouped": grouped}


def table(results, passes=OURS, heading="the five passes", digits=2):
    """The markdown table of docs/architecture.md (the passes by phase, least CPU time of
    the rounds, base and this tree; ``heading``: the sum of the least of each of
    ``passes``) from the results.  Its last column says whether both trees made the same
    grouped DAE and flat values (and, for results that have it, serialisations)."""
    lines = ["| case | tree | " + " | ".join(PHASES) + f" | {heading} | grouped DAE, "
             "flat values" + (", serialisations" if passes is not OURS else "") + " |",
             "|---" * (len(PHASES) + 4) + "|"]
    for case, s in results["summary"].items():
        for label in ("base", "this tree"):
            best = s[label]
            kept = [s["same grouped"], s["same values"]] + (
                [s["same serialisations"]] if passes is not OURS else [])
            same = ", ".join(["the same"] * len(kept)) if all(kept) else "NOT the same"
            lines.append(f"| {case} | {label} | " + " | ".join(
                f"{best[p]:.{digits}f}" for p in PHASES)
                + f" | {sum(best[p] for p in passes):.{digits}f} | "
                + (same if label == "this tree" else "") + " |")
    return "\n".join(lines)


def row(r):
    cells = " ".join(f"{r['cpu'].get(p, float('nan')):6.3f}" for p in PHASES)
    ours = sum(r["cpu"][p] for p in OURS)
    passes = sum(r["cpu"][p] for p in COMPILE)
    return (f"{r['round']:2d} {r['tree']:9s} {r['case']:10s} {r.get('collector', ''):7s} "
            f"{passes:6.3f} {ours:6.3f} | {cells} | "
            f"{r['grouped']} {r['values']} {r['residual']}  load {r['load']}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", metavar="REV", help="the base commit")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=tuple(CASES))
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--collector", nargs="+", default=list(COLLECTORS), choices=COLLECTORS)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--one", metavar="CASE", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one, args.collector[0])))
        return
    if not args.against:
        ap.error("--against REV is needed (the base the passes are compared with)")
    # imported here, not at the top: the children run this file with another tree on
    # PYTHONPATH, which need not have it
    from benchmarks.reporting import base_tree, write_results

    lines = [f"bench_passes: the compile passes by phase, CPU s of a fresh process each, "
             f"{args.against} (base) and this tree alternating "
             f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {load()} at the "
             f"start; 2 shared cores); 'compile' = {' + '.join(COMPILE)}, 'ours' = "
             f"{' + '.join(OURS)}", "",
             f"{'':2s} {'tree':9s} {'case':10s} {'gc':7s} {'compil':>6s} {'ours':>6s} | "
             + " ".join(f"{p[:6]:>6s}" for p in PHASES)
             + " | digests: grouped DAE, flat values, flat residual", ]
    print("\n".join(lines), flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tree = base_tree(args.against, tmp)
        for k in range(args.rounds):
            for case in args.cases:
                for collector in args.collector:
                    for label, root in (("base", tree), ("this tree", ROOT)):
                        with tempfile.TemporaryDirectory() as cache:
                            env = dict(os.environ, LTDMODEL_CACHE=cache,
                                       PYTHONPATH=str(root))
                            at = load()
                            out = subprocess.run(
                                [sys.executable, __file__, "--one", case, "--collector",
                                 collector], env=env, cwd=root, capture_output=True,
                                text=True, check=True)
                        r = json.loads(out.stdout.strip().splitlines()[-1])
                        r.update({"round": k, "tree": label, "case": case, "load": at,
                                  "collector": collector})
                        rows.append(r)
                        lines.append(row(r))
                        print(lines[-1], flush=True)
    lines += ["", "least CPU time over the rounds (s), base -> this tree:"]
    summary = {}
    for case in args.cases:
        for collector in args.collector:
            mine = [r for r in rows if r["case"] == case and r["collector"] == collector]
            best = {label: {p: min(r["cpu"][p] for r in mine if r["tree"] == label)
                            for p in PHASES} for label in ("base", "this tree")}
            total = {label: min(sum(r["cpu"][p] for p in COMPILE) for r in mine
                                if r["tree"] == label) for label in ("base", "this tree")}
            same = {q: len({r[q] for r in mine}) == 1
                    for q in ("grouped", "values", "residual", "observables")}
            summary[f"{case}, collector {collector}"] = {
                "case": case, "collector": collector, "base": best["base"],
                "this tree": best["this tree"], "compile passes": total,
                "same grouped": same["grouped"], "same values": same["values"],
                "same serialisations": same["residual"] and same["observables"]}
            b, t = total["base"], total["this tree"]
            lines.append(
                f"  {case}, collector {collector}: compile()'s passes (the least total of a "
                f"round) {b:.3f} -> {t:.3f} s ({t - b:+.3f} s, x{t / b:.2f}); "
                + ", ".join(f"{p} {best['base'][p]:.3f} -> {best['this tree'][p]:.3f}"
                            for p in PHASES) + "; the grouped DAE "
                + ("the same" if same["grouped"] else "NOT the same") + ", the flat "
                "residual's and observables' values " + ("the same" if same["values"]
                                                          else "NOT the same")
                + ", their serialisations " + ("the same" if same["residual"] and
                                               same["observables"] else "NOT the same"))
            for label in ("base", "this tree"):
                spent = [sum(r["gc"][p]["s"] for p in PHASES) for r in mine
                         if r["tree"] == label]
                full = [sum(r["gc"][p]["full"] for p in PHASES) for r in mine
                        if r["tree"] == label]
                lines.append(f"    {label}: the garbage collector's collections during the "
                             f"passes {min(spent):.2f}-{max(spent):.2f} s of wall time, "
                             f"{min(full)}-{max(full)} of them full (generation 2)")
    lines.append(f"load at the end {load()}")
    print("\n".join(lines[-3 * len(summary) - 2:]), flush=True)
    write_results(args.out, lines, {"against": args.against, "rows": rows, "summary": summary})


if __name__ == "__main__":
    main()
