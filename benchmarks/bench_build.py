"""The build of `ltd run full-braking` by phase (issue 23 item 2): train construction, each
compile pass, grouping, cache key, C compile or load, integrator; with the component
library's expression templates (the default) and, as the reference in the same run, the
same build with them off (``direct_building``: every law built in Python per instance, as
before the templates).

    PYTHONPATH=. python benchmarks/bench_build.py [--cases 212-wedge 212-lookup 848-wedge]
        [--integrate-848] [--out benchmarks/results/bench_build]

Each build runs in a fresh Python process, as `ltd run` does (the templates, the imports
and CasADi's own caches start empty; its peak memory is that process's ``ru_maxrss``):
"cold" with an empty library cache (a new ``LTDMODEL_CACHE`` folder: gcc runs), "warm"
with the library of the cold run on disk.  212 vehicles: the 1+1 consist (the study's
train); 848: 840 wagons behind 8 HXD1 (four 1+1 trains, bench_kernels.py's).
``--integrate-848`` also integrates the 848-vehicle brake (100 s, the study's settings)
once, in a process of its own, for the integration and memory targets.

The machine is shared (2 cores): every row prints the load average at its start, and the
ratio of each phase against the reference run next to it is what to read.  Writes
``OUT.txt`` and ``OUT.json``; ``--write-docs`` writes the table of docs/architecture.md
from ``OUT.json`` (tests/docs/test_quoted_results.py checks that it is).  Not a test.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.reporting import replace_block, write_results

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "bench_build"
#: case -> (gear, wagons or None for the consist's 210, locomotives)
CASES = {"212-wedge": ("wedge", None, 2), "212-lookup": ("lookup", None, 2),
         "848-wedge": ("wedge", 840, 8)}
#: the targets of issue 23 (s): (vehicles, cache) -> build
TARGETS = {("212", "warm"): 0.5, ("212", "cold"): 2.0, ("848", "warm"): 2.0,
           ("848", "cold"): 6.0}
#: the compile passes among PHASES
PASSES = ("flatten", "connect", "aliases", "definitions", "structure", "assemble")
PHASES = ("ahead", "train", "flatten", "connect", "aliases", "definitions", "structure", "assemble",
          "grouping", "key", "C", "model cache", "integrator")


def load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def one_build(case, templates, warm):
    """In this process: the build of ``case`` by phase (s) and the process's peak (MB),
    with the cyclic collector paused as ``ltd run``'s build has it (record.built; its
    collections of what the build made come after the build, in the run)."""
    from ltdmodel.modelling.collection import collection_paused

    with collection_paused():
        return _one_build(case, templates, warm)


def _one_build(case, templates, warm):
    import numpy as np
    from ltdmodel.components.train.spec import TOLERANCES
    from ltdmodel.studies.rigs import build_train, proxy_wagons

    from ltdmodel.codegen import ahead, library
    from ltdmodel.codegen.kernels import prefetch_vector_flags
    from ltdmodel.compiler import PASSES, Compilation
    from ltdmodel.modelling.templates import direct_building
    from ltdmodel.solvers.simulate import integrator

    gear, wagons, locos = CASES[case]
    times = {}

    def clock(name, fn):
        t0 = time.perf_counter()
        out = fn()
        times[name] = time.perf_counter() - t0
        return out

    def build():
        return build_train(gear, wagons, locomotives=locos)

    # as the build of `ltd run` starts (record.built): the probe, and on an empty store of
    # compiled kernels a small train's kernels compiled ahead (ltdmodel.codegen.ahead)
    prefetch_vector_flags()
    if not warm:
        clock("ahead", lambda: ahead.from_small_train(
            lambda: build_train(gear, proxy_wagons(locos), locomotives=locos)))
    if templates:
        train = clock("train", build)
    else:
        with direct_building():
            train = clock("train", build)
    c = Compilation(train)
    for name, run in PASSES:
        clock(name, lambda run=run: run(c))
    model = c.model
    clock("key", lambda: library.grouped_key(model))
    if not warm:  # a cached library is found without the grouping pass
        clock("grouping", lambda: model.grouped)
    f, why = clock("C", lambda: library.grouped_dae_function(model))
    t = np.linspace(0.0, 100.0, 10001)
    clock("integrator", lambda: integrator(model, t, **TOLERANCES))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # of the C phase (cold): gcc on the kernels' object file, which depends only on the
    # templates (a cache of kernels by template would keep it), the rest being the glue
    return {"phases": times, "total": sum(times.values()), "peak_MB": peak,
            "backend": why.split(";")[0], "states": model.nx,
            "C_kernels_s": library.stats["kernel_compile_time"],
            "c_phases": dict(library.stats.get("c_phases", {}))}


def one_cached(case):
    """In this process: the build of ``case`` as ``ltd run full-braking`` makes it, through
    the whole-model cache (components.train.record.built: loaded on a hit, else built,
    compiled and saved), then the integrator; and, not part of the build, the first
    outputs' cost on a hit (the model's SX read from its file)."""
    from argparse import Namespace

    import ltdmodel.studies
    import numpy as np
    from ltdmodel.components.train.record import built
    from ltdmodel.components.train.spec import TOLERANCES
    from ltdmodel.studies.full_braking import study_inputs, study_train

    from ltdmodel.codegen import model_cache
    from ltdmodel.solvers.simulate import integrator

    gear, wagons, locos = CASES[case]
    args = Namespace(gear=gear, wagons=wagons, speed_kmh=79.6, locomotives=locos,
                     tables="softplus", brake="calibrated")
    times = {}
    t0 = time.perf_counter()
    record, model, _ = built(study_inputs(args), lambda: study_train(args),
                             (ltdmodel.studies,))
    times["model cache"] = time.perf_counter() - t0
    t = np.linspace(0.0, 100.0, 10001)
    t0 = time.perf_counter()
    integrator(model, t, **TOLERANCES)
    times["integrator"] = time.perf_counter() - t0
    hit = model_cache.stats["hits"] == 1
    t0 = time.perf_counter()
    model.observables  # noqa: B018 - the deferred part: the SX of the outputs
    deferred = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"phases": times, "total": sum(times.values()), "peak_MB": peak,
            "hit": hit, "deferred_s": deferred if hit else None, "states": model.nx,
            "vehicles": record.n_vehicles}


def one_integration():
    """In this process: the 848-vehicle brake, built warm and integrated once."""
    import numpy as np
    from ltdmodel.components.train.spec import TOLERANCES
    from ltdmodel.studies.full_braking import analyse
    from ltdmodel.studies.rigs import build_train

    import ltdmodel as ltd

    tb = time.perf_counter()
    train = build_train("wedge", 840, locomotives=8)
    model = ltd.compile(train)
    res = ltd.simulate(model, np.linspace(0.0, 100.0, 10001), progress=False, **TOLERANCES)
    a = analyse(train, res)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"integration_s": res.wall_time, "build_s": time.perf_counter() - tb
            - res.wall_time, "steps": res.stats["nsteps"], "peak_MB": peak,
            "backend": res.stats["backend"], "distance_m": round(a["braking_distance_m"], 2),
            "peak_kN": round(a["max_coupler_force_kN"], 1)}


def in_process(args, cache):
    """Run this script's ``--one`` in a fresh process with LTDMODEL_CACHE=cache."""
    env = dict(os.environ, LTDMODEL_CACHE=str(cache), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, __file__, *args], env=env, cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def row(case, label, r, ref=None):
    ph = r["phases"]
    cells = " ".join(f"{ph.get(p, float('nan')):6.2f}" for p in PHASES)
    ratio = f"  x{r['total'] / ref['total']:.2f} of the plain build" if ref else ""
    return (f"{case:11s} {label:16s} {r['total']:6.2f} | {cells} | {r['peak_MB']:6.0f} MB"
            f"  load {r['load']}{ratio}")


DOC = ROOT / "docs" / "architecture.md"
BEGIN, END = "<!-- bench_build:begin -->", "<!-- bench_build:end -->"


def render(results):
    """The markdown block of docs/architecture.md (``--write-docs``) from the results."""
    phases = PHASES
    lines = ["| case | build | total (s) | " + " | ".join(phases) + " | peak (MB) | load "
             "| of the plain build |", "|---" * (len(phases) + 6) + "|"]
    for case, runs in results.items():
        if case.endswith("integration"):
            continue
        for label, r in runs.items():
            ref = runs["plain warm"]
            ratio = f"{r['total'] / ref['total']:.2f}" if label == "templates warm" else ""
            cells = " | ".join("-" if p not in r["phases"] else f"{r['phases'][p]:.2f}"
                               for p in phases)
            lines.append(f"| {case} | {label} | {r['total']:.2f} | {cells} | "
                         f"{r['peak_MB']:.0f} | {r['load'].split()[0]} | {ratio} |")
    lines.append("")
    for case, runs in results.items():
        if case.endswith("integration"):
            continue
        t, ref = runs["templates warm"], runs["plain warm"]
        lines.append(f"* {case}: the train's construction with templates takes "
                     f"{t['phases']['train'] / ref['phases']['train']:.2f} of the plain "
                     f"code's time, the whole warm build {t['total'] / ref['total']:.2f}.")
        cold = runs["templates cold"]
        if cold.get("c_phases") and "glue gcc" not in cold["c_phases"]:  # no MX glue
            lines.append(f"  Cold: of the C phase's {cold['phases']['C']:.2f} s, gcc and the "
                         f"link of the fused program's files {cold['C_kernels_s']:.2f} s (its "
                         f"kernels kept in a store by their C: \"The cold build\" below), "
                         f"writing its C the rest; the grouping pass "
                         f"{cold['phases']['grouping']:.2f} s.")
        elif cold.get("C_kernels_s"):
            lines.append(f"  Cold: of the C phase's {cold['phases']['C']:.2f} s, gcc on the "
                         f"kernels {cold['C_kernels_s']:.2f} s (they depend only on the "
                         f"templates), the MX glue's code generation and gcc the rest; "
                         f"the grouping pass {cold['phases']['grouping']:.2f} s.")
        if "model cache warm" in runs:
            c, miss = runs["model cache warm"], runs["model cache miss"]
            lines.append(f"  Through the model cache: warm {c['total']:.2f} s "
                         f"({c['total'] / t['total']:.2f} of the templates' warm build in "
                         f"the same run), and {c['deferred_s']:.2f} s more when the first "
                         f"outputs read the model's SX; a miss {miss['total']:.2f} s (the "
                         f"warm build and saving it).")
    r = results.get("848-integration")
    if r:
        lines += ["", f"848 vehicles, integrated once (100 s, warm library): "
                  f"{r['integration_s']:.1f} s, {r['steps']:,} steps, peak memory of the "
                  f"process {r['peak_MB']:.0f} MB, distance {r['distance_m']} m, peak "
                  f"{r['peak_kN']} kN (load {r['load'].split()[0]} at its start)."]
    return "\n".join(lines + [""] + target_lines(results))


def target_lines(results):
    """The issue's build targets against the run: one line each."""
    out = []
    for case, runs in results.items():
        if case.endswith("integration"):
            continue
        size = case.split("-")[0]
        for cache in ("warm", "cold"):
            r, target = runs[f"templates {cache}"], TARGETS[size, cache]
            train = r["phases"]["train"]
            label = "cold" if cache == "cold" else "warm without the model cache"
            out.append(f"* {case} {label}: {r['total']:.2f} s against {target} s: "
                       f"{'met' if r['total'] <= target else 'NOT met'} (train "
                       f"{train:.2f} s, the rest {r['total'] - train:.2f} s)")
        r, target = runs["model cache warm"], TARGETS[size, "warm"]
        out.append(f"* {case} warm through the model cache: {r['total']:.2f} s against "
                   f"{target} s: {'met' if r['total'] <= target else 'NOT met'}")
    return out


def write_docs(path):
    """Replace the block between BEGIN and END in docs/architecture.md by ``render``."""
    replace_block(DOC, BEGIN, END, render(json.loads(Path(path).read_text())))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=tuple(CASES))
    ap.add_argument("--integrate-848", action="store_true")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--write-docs", action="store_true",
                    help="only write docs/architecture.md's table from OUT.json")
    ap.add_argument("--one", nargs=3, metavar=("CASE", "TEMPLATES", "WARM"),
                    help=argparse.SUPPRESS)
    ap.add_argument("--integration", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--cached", metavar="CASE", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        case, templates, warm = args.one
        print(json.dumps(one_build(case, templates == "1", warm == "1")))
        return
    if args.integration:
        print(json.dumps(one_integration()))
        return
    if args.cached:
        print(json.dumps(one_cached(args.cached)))
        return
    if args.write_docs:
        write_docs(args.out.with_suffix(".json"))
        return
    lines = [f"bench_build: the build of ltd run full-braking by phase, each in a fresh "
             f"process ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
             f"{load()} at the start; 2 shared cores)", "",
             f"{'case':11s} {'build':16s} {'total':>6s} | "
             + " ".join(f"{p[:6]:>6s}" for p in PHASES) + " | peak"]
    print("\n".join(lines), flush=True)
    results = {}
    for case in args.cases:
        with tempfile.TemporaryDirectory() as cache:
            runs = {}
            for label, templates, warm in (("templates cold", "1", "0"),
                                           ("templates warm", "1", "1"),
                                           ("plain warm", "0", "1")):
                at = load()
                runs[label] = in_process(["--one", case, templates, warm], cache)
                runs[label]["load"] = at
            for label in ("model cache miss", "model cache warm"):  # the library warm
                at = load()
                runs[label] = in_process(["--cached", case], cache)
                runs[label]["load"] = at
            for label, r in runs.items():
                ref = runs["plain warm"] if label == "templates warm" else None
                lines.append(row(case, label, r, ref))
                print(lines[-1], flush=True)
            results[case] = runs
    lines += ["", "targets (issue 23): build <= 0.5 s warm / 2 s cold at 212 vehicles (both "
              "gears), <= 2 s warm / 6 s cold at 848"]
    lines += ["  " + t[2:] for t in target_lines(results)]
    if args.integrate_848:
        with tempfile.TemporaryDirectory() as cache:
            at = load()
            in_process(["--one", "848-wedge", "1", "0"], cache)  # the library, cold
            r = in_process(["--integration"], cache)
            r["load"] = at
        results["848-integration"] = r
        lines += ["", f"848 vehicles, integration: {r['integration_s']:.1f} s ({r['steps']} "
                  f"steps, {r['backend']}) against 60 s: "
                  f"{'met' if r['integration_s'] <= 60 else 'NOT met'}; peak memory of the "
                  f"process {r['peak_MB']:.0f} MB against 2,048 MB: "
                  f"{'met' if r['peak_MB'] <= 2048 else 'NOT met'}; distance "
                  f"{r['distance_m']} m, peak {r['peak_kN']} kN (load {r['load']} at its start)"]
    print("\n".join(lines[-(len(results) * 3 + 2):]), flush=True)
    write_results(args.out, lines, results)


if __name__ == "__main__":
    main()
