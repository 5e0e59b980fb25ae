"""The residual kernels on vectors against the loop form, and the Jacobian kernels' level
(issue 23's cold build; ltdmodel/codegen/vector_kernels.py): in one process per case,

* gcc's CPU time of each residual kernel file compiled alone, in the loop form (``omp
  simd``, gcc's vectoriser) and on vectors, at the residual kernels' level (least of
  three runs), and of each Jacobian kernel file at the level before (``-O2 -fno-gcse
  -fira-region=one``) and at ``-O1``;
* ``daeF`` and ``jacF`` per call on one thread (CPU us, medians of interleaved rounds) of
  the library built each way (the loop form with the Jacobian kernels at the level
  before: the library before this change);
* three integrations with each library, interleaved (the study's 100 s brake): their CPU
  times (the median in the docs), and whether the states are the same bit for bit.

    PYTHONPATH=. python benchmarks/bench_vector_kernels.py [--out ...] [--write-docs]

Writes OUT.txt and OUT.json; ``--write-docs`` writes docs/architecture.md's block from
OUT.json (tests/docs/test_quoted_results.py checks it).  Not a test.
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

import numpy as np

from benchmarks.reporting import replace_block, write_results

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "bench_vector_kernels"
DOC = ROOT / "docs" / "architecture.md"
BEGIN, END = "<!-- bench_vector_kernels:begin -->", "<!-- bench_vector_kernels:end -->"
CASES = {"212-wedge": "wedge", "212-lookup": "lookup"}
#: the Jacobian kernels' level before this change
JAC_BEFORE = "-O2 -fno-gcse -fira-region=one"


def load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def gcc_cpu(cmd, cwd, rounds=3):
    """The least CPU time (s) of ``rounds`` runs of the compiler command ``cmd``."""
    best = float("inf")
    for _ in range(rounds):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, cwd=cwd, check=True)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
    return best


def files_cpu(model, maths, levels, tmp):
    """{label: gcc CPU s} of the fused program's kernel files, written with ``maths``
    (None: the loop form), each compiled alone with its kind's level of ``levels``."""
    from ltdmodel.codegen import fused, kernels, library

    vec, _ = kernels.vector_flags()
    fp = fused.program(model, library._program(model), f"ltd{library.grouped_key(model)}",
                       maths=maths)
    out = {}
    for name, text in fp.files.items():
        kind = fp.kinds[name]
        if kind == "dispatch":
            continue
        (Path(tmp) / name).write_text(text)
        flags = (*levels[kind].split(), *(f for f in (*library.GROUPED_FLAGS, *vec)
                                          if not f.startswith("-O")))
        out[fp.labels[name]] = gcc_cpu(["gcc", *flags, "-fPIC", "-c", name, "-o",
                                        name[:-2] + ".o"], tmp)
    return out


def one_case(case, rounds=5):
    from ltdmodel.components.train.spec import TOLERANCES
    from ltdmodel.studies.rigs import build_train

    import ltdmodel as ltd
    from benchmarks.bench_fused import timed_call
    from ltdmodel.codegen import kernels, library, vector_kernels

    model = ltd.compile(build_train(CASES[case], None, locomotives=2))
    maths = vector_kernels.available(kernels.vector_flags()[0])
    tmp = tempfile.mkdtemp()
    r = {"states": model.nx, "load_start": load()}
    vec_levels = dict(library.FUSED_LEVELS)
    loop_levels = {**vec_levels, "jac": JAC_BEFORE}
    r["res_cpu_s"] = {
        "loop": {k: v for k, v in files_cpu(model, None, vec_levels, tmp).items()
                 if k.endswith(" res")},
        "vector": {k: v for k, v in files_cpu(model, maths, vec_levels, tmp).items()
                   if k.endswith(" res")}}
    r["jac_cpu_s"] = {
        JAC_BEFORE: {k: v for k, v in files_cpu(model, None, loop_levels, tmp).items()
                     if k.endswith(" jac")},
        "-O1": {k: v for k, v in files_cpu(model, None, vec_levels, tmp).items()
                if k.endswith(" jac")}}
    # the two libraries: before (loop form, Jacobian kernels at JAC_BEFORE) and now
    real, fs = vector_kernels.available, {}
    variants = {"before": (lambda flags: None, loop_levels), "now": (real, vec_levels)}
    for v, (avail, levels) in variants.items():
        vector_kernels.available = avail
        library.FUSED_LEVELS = tuple(levels.items())
        fs[v] = library.grouped_library_functions(model, directory=Path(tmp) / v)
    library.set_threads(1)
    xs = model.state_start / model.state_nominal
    args = [np.array([1.0]), xs, np.zeros(model.nz), model.parameter_vector(), np.zeros(0)]
    calls = {v: [] for v in fs}
    for _ in range(rounds):
        for v, (daeF, jacF) in fs.items():
            (dc, _), (jc, _) = timed_call(daeF, args, 200), timed_call(jacF, args, 50)
            calls[v].append((dc, jc))
    library.set_threads(None)
    r["daeF_us"] = {v: float(np.median([c[0] for c in cs])) for v, cs in calls.items()}
    r["jacF_us"] = {v: float(np.median([c[1] for c in cs])) for v, cs in calls.items()}
    t = np.linspace(0.0, 100.0, 10001)
    states, r["runs"] = {}, {v: {"cpu_s": [], "wall_s": [], "load": []} for v in variants}
    for k in range(3):  # interleaved, the order turned each round: the machine's drift
        for v in (list(variants) if k % 2 == 0 else list(variants)[::-1]):
            avail, levels = variants[v]
            vector_kernels.available = avail
            library.FUSED_LEVELS = tuple(levels.items())
            at = load()
            res = ltd.simulate(model, t, progress=False,
                               codegen={"directory": str(Path(tmp) / v)}, **TOLERANCES)
            states.setdefault(v, res.x)
            run = r["runs"][v]
            run["steps"] = res.stats["nsteps"]
            run["cpu_s"].append(res.cpu_time)
            run["wall_s"].append(res.wall_time)
            run["load"].append(at)
    for run in r["runs"].values():
        run["cpu_median_s"] = float(np.median(run["cpu_s"]))
    vector_kernels.available = real
    r["identical_states"] = bool(np.array_equal(states["before"], states["now"]))
    r["load_end"] = load()
    return r


def render(results):
    """The markdown block of docs/architecture.md from the results."""
    lines = ["| case | residual kernels, gcc CPU (s): loop form | on vectors | Jacobian "
             f"kernels: `{JAC_BEFORE}` | `-O1` | daeF (us): before | now | jacF (us): "
             "before | now | integration CPU (s, median of 3): before | now | states | load |",
             "|---" * 13 + "|"]
    notes = [""]
    for case, r in results.items():
        res = {form: sum(files.values()) for form, files in r["res_cpu_s"].items()}
        jac = {level: sum(files.values()) for level, files in r["jac_cpu_s"].items()}
        dae, jf, runs = r["daeF_us"], r["jacF_us"], r["runs"]
        lines.append(
            f"| {case} | {res['loop']:.2f} | {res['vector']:.2f} | {jac[JAC_BEFORE]:.2f} | "
            f"{jac['-O1']:.2f} | {dae['before']:.1f} | {dae['now']:.1f} | "
            f"{jf['before']:.1f} | {jf['now']:.1f} | {runs['before']['cpu_median_s']:.2f} | "
            f"{runs['now']['cpu_median_s']:.2f} | "
            f"{'identical' if r['identical_states'] else 'DIFFERENT'} | "
            f"{r['load_start'].split()[0]} |")
        notes.append(
            f"* {case}: the residual kernels on vectors take {res['vector'] / res['loop']:.2f} "
            f"of the loop form's gcc time, the Jacobian kernels at -O1 "
            f"{jac['-O1'] / jac[JAC_BEFORE]:.2f} of theirs; daeF "
            f"x{dae['now'] / dae['before']:.2f}, jacF x{jf['now'] / jf['before']:.2f}.")
    lines += notes
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--write-docs", action="store_true")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.write_docs:
        replace_block(DOC, BEGIN, END, render(json.loads(args.out.with_suffix(".json")
                                                         .read_text())))
        return
    if args.one:
        print(json.dumps(one_case(args.one)))
        return
    lines = [f"bench_vector_kernels ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
             f"load {load()}; 2 shared cores)"]
    results = {}
    for case in CASES:  # each in a fresh process and cache
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, LTDMODEL_CACHE=cache, PYTHONPATH=str(ROOT))
            out = subprocess.run([sys.executable, __file__, "--one", case], env=env, cwd=ROOT,
                                 capture_output=True, text=True, check=True)
        r = results[case] = json.loads(out.stdout.strip().splitlines()[-1])
        lines.append(f"{case} ({r['states']} states, load {r['load_start']} -> "
                     f"{r['load_end']}):")
        for kind, key in (("residual", "res_cpu_s"), ("Jacobian", "jac_cpu_s")):
            for form, files in r[key].items():
                lines.append(f"  {kind} kernels, {form}: gcc CPU {sum(files.values()):.2f} s ("
                             + ", ".join(f"{k} {v:.2f}" for k, v in files.items()) + ")")
        for q in ("daeF_us", "jacF_us"):
            lines.append(f"  {q}: before {r[q]['before']:.1f}, now {r[q]['now']:.1f} "
                         f"(x{r[q]['now'] / r[q]['before']:.3f})")
        for v, run in r["runs"].items():
            lines.append(f"  integration, {v}: {run['steps']} steps, CPU " + ", ".join(
                f"{c:.2f}" for c in run["cpu_s"]) + f" s (median {run['cpu_median_s']:.2f}), "
                f"wall " + ", ".join(f"{w:.2f}" for w in run["wall_s"]) + " s (loads "
                + "; ".join(run["load"]) + ")")
        lines.append(f"  states bit for bit the same: {r['identical_states']}")
        print("\n".join(lines[-9:]), flush=True)
    write_results(args.out, lines, results)


if __name__ == "__main__":
    main()
