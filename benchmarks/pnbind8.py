"""The build of pneumatic-brake trains by phase, before and after their per-vehicle
components were bound to prototypes (issues 22/23: the pipe segments, leaks and wagon
brakes, ltdmodel.modelling.instances), the calibrated brake's build of the same trains in
the same run as the reference.

    PYTHONPATH=. python benchmarks/pnbind8.py [--cases dp_2p100p1p100 real_train freight_30
        212-full-braking] [--repeat 2] [--base d86f525] [--out benchmarks/results/pnbind8]

Cases: the sample consists studies/consists/NAME.toml (``Train.from_toml(path,
brake=...)``, as ``ltd simulate`` builds them) and the 212-vehicle full-braking study's
train (studies.rigs.build_train("wedge", brake=...)).  Each build runs in a fresh process
with the whole-model cache off (``LTDMODEL_MODEL_CACHE=0``) and this run's own
``LTDMODEL_CACHE``: first once per case and brake with that folder empty (``cold``: gcc
compiles the kernels no earlier case stored), then ``--repeat`` times for the old code
(``--base``, read with ``git archive``) and this tree alternately, and the calibrated
brake on this tree (``warm``: the compiled library found on disk), the fastest kept.
Phases, wall and CPU seconds: ``train`` (construction), ``passes`` (flatten to assemble),
``key`` (library.grouped_key, with the grouping pass), ``C`` (the library: compiled or
loaded; gcc runs in child processes, whose CPU is not this process's: see the wall
clock), ``integrator`` (its construction); ``build`` is their sum.  Each run hashes its
model's serialised residual and observables (outside the clocks): the same digest before
and after is the same model, byte for byte.  The load average is recorded at each run's
start (1 min).  Writes OUT.txt and OUT.json (``--text``: OUT.txt again from OUT.json);
docs/architecture.md ("Instances") quotes :func:`table` of the JSON
(tests/docs/test_quoted_results.py checks it).  Measurement only.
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
OUT = ROOT / "benchmarks" / "results" / "pnbind8"
CASES = ("dp_2p100p1p100", "real_train", "freight_30", "212-full-braking")
PHASES = ("train", "passes", "key", "C", "integrator")


def build(case, brake):
    """The train of ``case`` with ``brake`` (this process's tree)."""
    if case == "212-full-braking":
        from ltdmodel.studies.rigs import build_train

        return build_train("wedge", brake=brake)
    from ltdmodel.components.train.train import Train

    return Train.from_toml(ROOT / "studies" / "consists" / f"{case}.toml", brake=brake)


def one(case, brake):
    """In this process: the phases of ``case`` (wall s, CPU s) and its model's digest."""
    import numpy as np
    from ltdmodel.components.train.spec import TOLERANCES

    from ltdmodel.codegen import library
    from ltdmodel.compiler import PASSES, Compilation
    from ltdmodel.solvers.simulate import integrator

    wall, cpu = {}, {}

    def clock(name, fn):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall[name] = wall.get(name, 0.0) + time.perf_counter() - t0
        cpu[name] = cpu.get(name, 0.0) + time.process_time() - c0
        return out

    train = clock("train", lambda: build(case, brake))
    c = Compilation(train)
    for _, run in PASSES:
        clock("passes", lambda run=run: run(c))
    m = c.model
    m.solver_defaults = dict(train.solver_defaults)  # as compile() sets them
    clock("key", lambda: library.grouped_key(m))
    _, why = clock("C", lambda: library.grouped_dae_function(m))
    t = np.linspace(0.0, 100.0, 1001)
    clock("integrator", lambda: integrator(m, t, **TOLERANCES))
    model = hashlib.sha256(m.residual_function().serialize().encode()
                           + m.observable_function().serialize().encode()).hexdigest()[:16]
    return {"wall": wall, "cpu": cpu, "build_wall": sum(wall.values()),
            "build_cpu": sum(cpu.values()), "library": why.split(";")[0].split(" /")[0],
            "gcc_s": library.stats.get("kernel_compile_time", 0.0),
            "kernels_compiled": library.stats.get("kernels_stored", 0),
            "kernels_found": library.stats.get("kernels_found", 0),
            "model": model, "states": m.nx}


def run_one(tree, case, brake, cache):
    env = dict(os.environ, PYTHONPATH=str(tree), LTDMODEL_CACHE=str(cache),
               LTDMODEL_MODEL_CACHE="0")
    load = os.getloadavg()
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--one", case,
                          brake, "--tree", str(tree)], env=env, cwd=tree,
                         capture_output=True, text=True, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r["load"] = [round(x, 2) for x in load]
    return r


def fastest(runs):
    return min(runs, key=lambda r: r["build_cpu"])


def report(results):
    """The text table: per case, the cold run, the fastest warm run of each variant."""
    lines = [f"pnbind8: the build of pneumatic-brake trains by phase, {results['base']} "
             f"(before) against {results['head']} (after), the calibrated brake on the "
             f"after tree as the reference; fresh processes, LTDMODEL_MODEL_CACHE=0, "
             f"fastest of {results['repeat']} ({results['date']}; 2 shared cores)", "",
             f"{'case':18s} {'variant':22s} {'states':>6s} "
             + " ".join(f"{p:>14s}" for p in PHASES) + f" {'build':>14s} {'load':>10s}",
             f"{'':18s} {'':22s} {'':>6s} " + " ".join(f"{'CPU / wall s':>14s}"
                                                       for _ in PHASES + ("build",))]
    for case, r in results["cases"].items():
        rows = [("cold (after)", r["cold"])] + [
            (f"warm {v}", fastest(r["warm"][v])) for v in r["warm"]]
        for label, x in rows:
            cells = " ".join(f"{x['cpu'][p]:6.2f} /{x['wall'][p]:6.2f}" for p in PHASES)
            lines.append(f"{case:18s} {label:22s} {x['states']:6d} {cells} "
                         f"{x['build_cpu']:6.2f} /{x['build_wall']:6.2f} "
                         f"{x['load'][0]:4.1f}")
        s = r["summary"]
        lines.append(f"{'':18s} pneumatic after/before: train x{s['train_cpu_ratio']:.2f}, "
                     f"build x{s['build_cpu_ratio']:.2f} (CPU); after/calibrated: build "
                     f"x{s['build_cpu_vs_calibrated']:.2f} (CPU), "
                     f"x{s['build_wall_vs_calibrated']:.2f} (wall); same model before "
                     f"and after: {'yes' if s['same_model'] else 'NO'}; cold: "
                     f"{r['cold']['kernels_compiled']} kernels compiled "
                     f"({r['cold']['gcc_s']:.1f} s), {r['cold']['kernels_found']} found")
        lines.append("")
    return "\n".join(lines)


def table(results):
    """The markdown table of docs/architecture.md ("Instances"): per case, the fastest
    warm builds' CPU seconds (the library on disk) and the cold run's gcc."""
    rows = ["| case (states) | train before (s CPU) | after | build before | after | "
            "calibrated build | after / calibrated | cold gcc (s, kernels) | same model | "
            "load |", "|---|---|---|---|---|---|---|---|---|---|"]
    for case, r in results["cases"].items():
        b, a = fastest(r["warm"]["pneumatic before"]), fastest(r["warm"]["pneumatic after"])
        cal, cold = fastest(r["warm"]["calibrated after"]), r["cold"]
        loads = [x["load"][0] for v in r["warm"].values() for x in v]
        rows.append(f"| {case} ({a['states']:,}) | {b['cpu']['train']:.2f} | "
                    f"{a['cpu']['train']:.2f} | {b['build_cpu']:.2f} | {a['build_cpu']:.2f} | "
                    f"{cal['build_cpu']:.2f} | {r['summary']['build_cpu_vs_calibrated']:.2f} | "
                    f"{cold['gcc_s']:.1f}, {cold['kernels_compiled']} | "
                    f"{'yes' if r['summary']['same_model'] else 'NO'} | "
                    f"{min(loads):.1f}-{max(loads):.1f} |")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--base", default="d86f525")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--text", action="store_true",
                    help="only write OUT.txt again from OUT.json")
    ap.add_argument("--one", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--tree", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        global ROOT
        ROOT = Path(args.tree)  # the consists of the tree that builds them
        print(json.dumps(one(*args.one)))
        return
    if args.text:
        results = json.loads(args.out.with_suffix(".json").read_text())
        args.out.with_suffix(".txt").write_text(report(results) + "\n" + table(results) + "\n")
        return
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True, check=True).stdout.strip()
    results = {"base": args.base, "head": head, "repeat": args.repeat,
               "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "cases": {}}
    from benchmarks.reporting import base_tree  # here: a child runs this file on the base tree

    with tempfile.TemporaryDirectory() as tmp:
        trees = {"pneumatic before": base_tree(args.base, tmp), "pneumatic after": ROOT}
        cache = Path(tmp) / "cache"  # this run's own, empty at its start
        for case in args.cases:
            r = {"cold": run_one(ROOT, case, "pneumatic", cache)}
            run_one(ROOT, case, "calibrated", cache)  # its library on disk too
            r["warm"] = {v: [] for v in (*trees, "calibrated after")}
            for _ in range(args.repeat):
                for label, tree in trees.items():
                    r["warm"][label].append(run_one(tree, case, "pneumatic", cache))
                r["warm"]["calibrated after"].append(run_one(ROOT, case, "calibrated",
                                                             cache))
            b, a = fastest(r["warm"]["pneumatic before"]), fastest(r["warm"]["pneumatic after"])
            cal = fastest(r["warm"]["calibrated after"])
            models = {x["model"] for v in trees for x in r["warm"][v]} | {r["cold"]["model"]}
            r["summary"] = {
                "train_cpu_ratio": a["cpu"]["train"] / b["cpu"]["train"],
                "build_cpu_ratio": a["build_cpu"] / b["build_cpu"],
                "build_cpu_vs_calibrated": a["build_cpu"] / cal["build_cpu"],
                "build_wall_vs_calibrated": a["build_wall"] / cal["build_wall"],
                "same_model": len(models) == 1}
            results["cases"][case] = r
            print(report({**results, "cases": {case: r}}).splitlines()[-3:], flush=True)
    text = report(results) + "\n" + table(results)
    args.out.with_suffix(".txt").write_text(text + "\n")  # as --text writes it
    args.out.with_suffix(".json").write_text(json.dumps(results, indent=1) + "\n")
    print(text)


if __name__ == "__main__":
    main()
