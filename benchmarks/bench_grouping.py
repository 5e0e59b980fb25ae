"""The compile passes that issue 23's cost-per-instance work changed (definitions,
assemble, grouping), before and after, in one process: the passes of commit ``BASE``
(read from git, loaded as modules of their own) and this tree's, alternating on the same
train, with a check that both make the same model.

    PYTHONPATH=. python benchmarks/bench_grouping.py [--cases 212-wedge 212-lookup 848-wedge]
        [--repeats 3] [--out benchmarks/results/bench_grouping]

Each case builds ``ltd run full-braking``'s train (bench_build.py's cases), runs flatten,
connect and aliases once, then ``--repeats`` times the definitions, structure, assemble
and grouping passes of the old code and of the new, in alternating order.  Printed per
pass: the fastest and the median time of each, their ratio, and the grouping pass's time
per component instance.  "Identical" compares the two models: the flat residual's and
the observables' serialisations (the compiled library's key hashes the first) and
everything the grouped DAE holds.  The machine is shared (2 cores): the load is printed at
the start and the end of each case; read the ratios, not the times.  Not a test.
"""

import argparse
import hashlib
import importlib
import os
import statistics
import subprocess
import sys
import time
import types
from pathlib import Path

from benchmarks.reporting import write_results

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree's ltdmodel, not an installed one
OUT = ROOT / "benchmarks" / "results" / "bench_grouping"
#: the commit before the work (the passes as they were)
BASE = "659b4e68ba"
#: case -> (gear, wagons or None for the consist's 210, locomotives), as bench_build.py
CASES = {"212-wedge": ("wedge", None, 2), "212-lookup": ("lookup", None, 2),
         "848-wedge": ("wedge", 840, 8)}
TIMED = ("definitions", "assemble", "grouping")


def load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def base_module(path, name, **overrides):
    """The module ``path`` of commit BASE, executed as a module of its own (``overrides``:
    names replaced after it ran, such as the old grouping pass in the old assemble)."""
    src = subprocess.run(["git", "show", f"{BASE}:{path}"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    mod = types.ModuleType(name)
    exec(compile(src, f"{BASE}:{path}", "exec"), mod.__dict__)  # noqa: S102 - our own code
    mod.__dict__.update(overrides)
    return mod


def digest(model):
    """A hash of the model's flat residual, observables and grouped DAE."""
    g = model.grouped
    text = repr((model.residual_function().serialize(),
                 model.observable_function().serialize(),
                 [(x.name, x.template.serialize(), x.owners, x.gather.tolist(), x.base,
                   x.level) for x in g.groups],
                 g.levels, g.ode_index.tolist(), g.alg_index.tolist(), g.n_work,
                 g.constants.tobytes().hex()))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def one_case(case, repeats):
    from ltdmodel.studies.rigs import build_train

    from ltdmodel.compiler import PASSES, Compilation
    from ltdmodel.compiler.structure import check_structure

    old_g = base_module("ltdmodel/compiler/grouping.py", "old_grouping")
    old = {"definitions": base_module("ltdmodel/compiler/definitions.py", "old_definitions"),
           "assemble": base_module("ltdmodel/compiler/assemble.py", "old_assemble",
                                   group_by_type=old_g.group_by_type)}
    new = {p: importlib.import_module(f"ltdmodel.compiler.{p}")
           for p in ("definitions", "assemble")}
    gear, wagons, locos = CASES[case]
    at = load()
    c = Compilation(build_train(gear, wagons, locomotives=locos))
    for _, run in PASSES[:3]:  # flatten, connect, aliases: unchanged
        run(c)
    times = {(code, p): [] for code in ("old", "new") for p in TIMED}
    digests, instances = {}, None
    for rep in range(repeats):
        for code in (("old", "new") if rep % 2 == 0 else ("new", "old")):
            mods = old if code == "old" else new
            t0 = time.perf_counter()
            dfn = mods["definitions"].find_definitions(c.var, c.al)
            t1 = time.perf_counter()
            st = check_structure(c.var, c.al, dfn)
            t2 = time.perf_counter()
            model = mods["assemble"].assemble(c.flat, c.var, c.al, dfn, st)
            t3 = time.perf_counter()
            g = model.grouped
            t4 = time.perf_counter()
            for p, dt in zip(TIMED, (t1 - t0, t3 - t2, t4 - t3)):
                times[code, p].append(dt)
            instances = sum(x.n for x in g.groups)
            if rep == 0:
                digests[code] = digest(model)
            del model, g, dfn, st
    summary = {}
    for p in TIMED:
        o, n = times["old", p], times["new", p]
        summary[p] = {"old_min": min(o), "new_min": min(n), "old_median": statistics.median(o),
                      "new_median": statistics.median(n), "ratio_min": min(n) / min(o)}
    return {"phases": summary, "times": {f"{k[0]} {k[1]}": v for k, v in times.items()},
            "instances": instances, "identical": digests["old"] == digests["new"],
            "digest": digests["new"], "load_start": at, "load_end": load(),
            "repeats": repeats}


def report(case, r):
    lines = [f"{case}: {r['instances']} component instances, {r['repeats']} runs of each "
             f"code (load {r['load_start']} at the start, {r['load_end']} at the end); "
             f"the same model: {'yes' if r['identical'] else 'NO'} ({r['digest']})"]
    for p, s in r["phases"].items():
        lines.append(f"  {p:12s} old {s['old_min']:6.3f} s (median {s['old_median']:6.3f})"
                     f"   new {s['new_min']:6.3f} s (median {s['new_median']:6.3f})"
                     f"   new/old {s['ratio_min']:.2f}")
    g = r["phases"]["grouping"]
    lines.append(f"  grouping per instance: old {1e3 * g['old_min'] / r['instances']:.2f} ms,"
                 f" new {1e3 * g['new_min'] / r['instances']:.2f} ms (fastest runs)")
    return lines


def table(results):
    """The table of docs/architecture.md ("The passes' cost per instance"): the fastest
    run of each pass, old and new (tests/docs/test_quoted_results.py checks it is this)."""
    lines = ["| case | grouping old (s) | new (s) | per instance old (ms) | new (ms) "
             "| assemble old (s) | new (s) | definitions old (s) | new (s) |",
             "|---" * 9 + "|"]
    for case, r in results.items():
        g, a, d = (r["phases"][p] for p in ("grouping", "assemble", "definitions"))
        per = [1e3 * g[k] / r["instances"] for k in ("old_min", "new_min")]
        lines.append(f"| {case} | {g['old_min']:.2f} | {g['new_min']:.2f} | {per[0]:.2f} | "
                     f"{per[1]:.2f} | {a['old_min']:.2f} | {a['new_min']:.2f} | "
                     f"{d['old_min']:.2f} | {d['new_min']:.2f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=tuple(CASES))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    lines = [f"bench_grouping: definitions, assemble and grouping of commit {BASE} (old) "
             f"and of this tree (new), alternating in one process "
             f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; 2 shared cores)", ""]
    print("\n".join(lines), flush=True)
    results = {}
    for case in args.cases:
        results[case] = one_case(case, args.repeats)
        lines += report(case, results[case])
        print("\n".join(report(case, results[case])), flush=True)
    write_results(args.out, lines, results)


if __name__ == "__main__":
    main()
