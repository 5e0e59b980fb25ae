"""Issue 23's cold build (an empty library cache) of `ltd run full-braking`, taken apart:
the Python phases, and inside the C phase each compiler run (its file, bytes, wall and CPU
seconds), what the levers on it would give, and the floor of a compiler run here.

    PYTHONPATH=. python benchmarks/bench_build_cold.py [--cases 212-wedge 212-lookup
        848-wedge] [--files] [--runtime] [--profile] [--out benchmarks/results/bench_build_cold]

For each case (benchmarks/bench_build.py's trains), in fresh processes as `ltd run` builds:

* ``cold``: an empty ``LTDMODEL_CACHE`` (gcc runs), phase by phase (bench_build.py's
  phases), the C phase by part (``library.stats["c_phases"]``: the chain program and the
  fused C text in Python, the kernels' gcc runs, their link, the MX glue's Functions, its C
  and gcc, the library's link and load) and every gcc run (``library.stats["gcc"]``);
* ``new train, known templates``: a second train of another size (212 <-> 848 wagons, the
  same gear) with the cache of the first: what the cache of compiled kernels (by the
  kernel's C and flags) leaves to compile.  Not cold: its own row.

``--files``: each C file of the fused program of the first case compiled alone, one after
the other, at -O2, -O1 and -O0 (CPU seconds of the compiler: the machine is shared, CPU
is what a file costs), and the floor: gcc on an empty file, and a link.
``--runtime``: the 212-vehicle library at -O2 and at -O1 in one process: daeF and jacF per
call (interleaved, medians), the whole integration, and whether the states are identical.
``--profile``: cProfile of the Python phases (train, passes, key) of the first case.
Each row prints the load average at its start (2 shared cores).  Writes ``OUT.txt`` and
``OUT.json``.  Not a test.
"""

import argparse
import cProfile
import io
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.reporting import write_results

try:
    import bench_build
except ImportError:  # imported as benchmarks.bench_build_cold (tests/docs)
    from benchmarks import bench_build

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "bench_build_cold"
#: the other train of each case, built with the first one's cache: (gear, wagons, locos)
OTHER = {"212-wedge": ("wedge", 840, 8), "212-lookup": ("lookup", 840, 8),
         "848-wedge": ("wedge", None, 2)}

lines = []


def say(text):
    print(text, flush=True)
    lines.append(text)


def load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def one_cold(case, other=False):
    """In this process: bench_build's build of ``case`` (``other``: OTHER's train of it)
    with the C phase's parts and compiler runs."""
    from ltdmodel.codegen import library

    if other:
        bench_build.CASES[case] = OTHER[case]
    r = bench_build.one_build(case, True, False)
    r["c_phases"] = dict(library.stats["c_phases"])
    labels = library.stats["labels"]
    r["gcc"] = [(labels.get(name, name), *rest) for name, *rest in library.stats["gcc"]]
    r["kernels_found"] = library.stats["kernels_found"]
    _, wagons, locos = bench_build.CASES[case]
    r["vehicles"] = (wagons or 210) + locos
    return r


def in_process(args, cache):
    env = dict(os.environ, LTDMODEL_CACHE=str(cache), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, __file__, *args], env=env, cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def report(case, label, r):
    ph = r["phases"]
    say(f"{case} {label}: {r['total']:.2f} s (load {r['load']}), {r['states']} states")
    say("  " + ", ".join(f"{p} {ph[p]:.2f}" for p in bench_build.PHASES if p in ph))
    py = sum(v for p, v in ph.items() if p != "C")
    say(f"  Python phases (all but C) {py:.2f} s; C {ph['C']:.2f} s, of it: "
        + ", ".join(f"{k} {v:.2f}" for k, v in r["c_phases"].items()))
    cpu = sum(g[3] for g in r["gcc"])
    say(f"  {len(r['gcc'])} gcc runs, CPU {cpu:.2f} s in all ({r['kernels_found']} kernels "
        "found in the store):")
    for name, size, wall, c in sorted(r["gcc"], key=lambda g: -g[3]):
        say(f"    {name:28s} {size / 1e3:7.1f} kB  wall {wall:5.2f} s  CPU {c:5.2f} s")


def compile_cpu(compiler, flags, src, obj):
    """CPU seconds (user + system) of one compiler run, and its wall seconds."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([compiler, *flags, "-fPIC", "-c", str(src), "-o", str(obj)],
                            cwd=Path(src).parent)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    assert proc.returncode == 0, src
    return usage.ru_utime + usage.ru_stime, time.perf_counter() - t0


def files(case):
    """Each C file of ``case``'s fused program alone at -O2, -O1, -O0, and the floor."""
    from ltdmodel.studies.rigs import build_train

    from ltdmodel.codegen import fused, kernels, library
    from ltdmodel.compiler import compile as ltd_compile
    from ltdmodel.config import GROUPED_FLAGS

    gear, wagons, locos = bench_build.CASES[case]
    model = ltd_compile(build_train(gear, wagons, locomotives=locos))
    key = library.grouped_key(model)
    fp = fused.program(model, library._program(model), f"ltd{key}")
    vec, _ = kernels.vector_flags()
    out = {"files": {}, "floor": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in fp.data.items():
            (Path(tmp) / name).write_bytes(data)
        for name, text in fp.files.items():
            src = Path(tmp) / name
            src.write_text(text)
            row = {"bytes": len(text)}
            for opt in ("-O2", "-O1", "-O0"):
                flags = (opt, "-fno-semantic-interposition", *vec)
                row[opt] = compile_cpu("gcc", flags, src, Path(tmp) / "x.o")
            # the library's own flags for this kind of file (library.FUSED_LEVELS)
            own = library.level_flags((*GROUPED_FLAGS, *vec), fp.kinds[name])
            row["library"] = compile_cpu("gcc", own, src, Path(tmp) / "x.o")
            row["library_flags"] = " ".join(f for f in own if f.startswith(("-O", "-fno-g",
                                                                           "-fira")))
            out["files"][fp.labels[name]] = row
        out["data_bytes"] = sum(len(d) for d in fp.data.values())
        empty = Path(tmp) / "empty.c"
        empty.write_text("int ltd_empty(void) { return 0; }\n")
        out["floor"]["gcc -O2 of a one-line file"] = compile_cpu(
            "gcc", ("-O2",), empty, Path(tmp) / "e.o")
        out["floor"]["gcc -O2 with the kernels' flags"] = compile_cpu(
            "gcc", ("-O2", *vec), empty, Path(tmp) / "e.o")
        t0 = time.perf_counter()
        subprocess.run(["gcc", "-shared", str(Path(tmp) / "e.o"), "-o",
                        str(Path(tmp) / "e.so")], check=True)
        out["floor"]["link of it"] = (None, time.perf_counter() - t0)
    return out


#: the optimisation levels compared by --runtime (library.FUSED_LEVELS: residual kernels,
#: Jacobian kernels, dispatch file)
LEVELS = {"all -O2": ("-O2", "-O2", "-O2"), "res -O1": ("-O1", "-O2", "-O2"),
          "res -O1, jac -O2 -fno-gcse": ("-O1", "-O2 -fno-gcse", "-O2"),
          "res -O1, jac -O2 -fno-gcse -fira-region=one":
              ("-O1", "-O2 -fno-gcse -fira-region=one", "-O2"),
          "res, dispatch -O1": ("-O1", "-O2", "-O1"), "all -O1": ("-O1", "-O1", "-O1")}


def runtime(case, rounds=5):
    """``case``'s library at each of LEVELS in this process (each in a folder of its own,
    compiled there: the CPU of its gcc runs): daeF and jacF per call on one thread
    (interleaved round after round, medians of CPU us), one integration each (CPU s),
    and whether the runs' states are bit for bit the same as the first's."""
    import numpy as np
    from bench_fused import timed_call
    from ltdmodel.components.train.spec import TOLERANCES
    from ltdmodel.studies.rigs import build_train

    import ltdmodel as ltd
    from ltdmodel.codegen import library

    gear, wagons, locos = bench_build.CASES[case]
    model = ltd.compile(build_train(gear, wagons, locomotives=locos))
    t = np.linspace(0.0, 100.0, 10001)
    out = {"calls": [], "runs": {}, "compile_cpu_s": {}}
    tmp = tempfile.mkdtemp()
    fs = {}
    for v, levels in LEVELS.items():
        library.FUSED_LEVELS = tuple(zip(("res", "jac", "dispatch"), levels))
        n = len(library.stats["gcc"])
        fs[v] = library.grouped_library_functions(model, directory=Path(tmp) / v)
        out["compile_cpu_s"][v] = sum(g[3] for g in library.stats["gcc"][n:])
    library.set_threads(1)  # one thread: the code's own speed
    xs = model.state_start / model.state_nominal
    args = [np.array([1.0]), xs, np.zeros(model.nz), model.parameter_vector(), np.zeros(0)]
    for k in range(rounds):
        for v, (daeF, jacF) in fs.items():
            (dc, _), (jc, _) = timed_call(daeF, args, 200), timed_call(jacF, args, 50)
            out["calls"].append({"round": k, "levels": v, "daeF_cpu_us": dc,
                                 "jacF_cpu_us": jc, "load": load()})
    library.set_threads(None)
    states = {}
    for v, levels in LEVELS.items():
        library.FUSED_LEVELS = tuple(zip(("res", "jac", "dispatch"), levels))
        at = load()
        res = ltd.simulate(model, t, progress=False, codegen={"directory": str(Path(tmp) / v)},
                           **TOLERANCES)
        states[v] = res.x
        out["runs"][v] = {"steps": res.stats["nsteps"], "cpu_s": res.cpu_time,
                          "wall_s": res.wall_time, "load": at}
    first = next(iter(LEVELS))
    out["identical_states"] = {v: bool(np.array_equal(states[first], x))
                               for v, x in states.items()}
    out["medians"] = {v: {q: float(np.median([r[q] for r in out["calls"] if r["levels"] == v]))
                          for q in ("daeF_cpu_us", "jacF_cpu_us")} for v in LEVELS}
    return out


def profile(case):
    """cProfile of ``case``'s Python phases (train, passes, key), the top functions."""
    from ltdmodel.studies.rigs import build_train

    from ltdmodel.codegen import library
    from ltdmodel.compiler import PASSES, Compilation

    gear, wagons, locos = bench_build.CASES[case]
    pr = cProfile.Profile()
    pr.enable()
    c = Compilation(build_train(gear, wagons, locomotives=locos))
    for _, run in PASSES:
        run(c)
    library.grouped_key(c.model)
    c.model.grouped  # noqa: B018 - the grouping pass
    pr.disable()
    text = io.StringIO()
    pstats.Stats(pr, stream=text).sort_stats("tottime").print_stats(25)
    return text.getvalue()


def against(rev, cases, rounds):
    """bench_build.py's cold build (``--one CASE 1 0``, a fresh process and an empty cache
    each) of the tree of commit ``rev`` (read from git) and of this tree, alternating,
    ``rounds`` times: the build's total (s, wall) and the CPU of its process tree (s: the
    process and the compilers it waited for)."""
    rows = []
    with tempfile.TemporaryDirectory() as tree:
        subprocess.run(f"git -C {ROOT} archive {rev} | tar -x -C {tree}", shell=True,
                       check=True)
        for k in range(rounds):
            for label, root in (("base", Path(tree)), ("this tree", ROOT)):
                for case in cases:
                    with tempfile.TemporaryDirectory() as cache:
                        env = dict(os.environ, LTDMODEL_CACHE=cache, PYTHONPATH=str(root))
                        at = load()
                        proc = subprocess.Popen(
                            [sys.executable, str(root / "benchmarks" / "bench_build.py"),
                             "--one", case, "1", "0"], env=env, cwd=root,
                            stdout=subprocess.PIPE, text=True)
                        out = proc.stdout.read()
                        _, status, usage = os.wait4(proc.pid, 0)
                        assert os.waitstatus_to_exitcode(status) == 0, (label, case)
                        r = json.loads(out.strip().splitlines()[-1])
                        rows.append({"round": k, "tree": label, "case": case,
                                     "total": r["total"], "C": r["phases"]["C"],
                                     "cpu": usage.ru_utime + usage.ru_stime, "load": at})
    return {"rev": rev, "rows": rows}


DOC = ROOT / "docs" / "architecture.md"
BEGIN, END = "<!-- bench_build_cold:begin -->", "<!-- bench_build_cold:end -->"
#: results' entries that are not cases
EXTRAS = ("files", "runtime", "profile", "against")
NEW = "new train, known templates"


def python_s(r):
    """The build's Python phases (all but the C phase), s."""
    return sum(v for p, v in r["phases"].items() if p != "C")


def gcc_cpu(r):
    return sum(g[3] for g in r["gcc"])


def against_medians(r):
    """(case, base medians, this tree's medians) of an ``against`` run."""
    import statistics

    out = []
    for case in dict.fromkeys(row["case"] for row in r["rows"]):
        med = [{q: statistics.median(row[q] for row in r["rows"]
                                     if row["case"] == case and row["tree"] == tree)
                for q in ("total", "C", "cpu")} for tree in ("base", "this tree")]
        out.append((case, *med))
    return out


def render(results):
    """The markdown block of docs/architecture.md (``--write-docs``) from the results."""
    out = ["| case | build | total (s) | Python phases (s) | C (s) | gcc runs | gcc CPU (s) "
           "| largest (gcc CPU s) | load |", "|---" * 9 + "|"]
    for case, runs in results.items():
        if case in EXTRAS:
            continue
        for label, r in runs.items():
            top = ", ".join(f"{n} {c:.2f}" for n, _, _, c in
                            sorted(r["gcc"], key=lambda g: -g[3])[:2])
            name = label if label == "cold" else (
                f"{NEW} ({r['vehicles']} vehicles, after the cold build)")
            out.append(f"| {case} | {name} | {r['total']:.2f} | {python_s(r):.2f} | "
                       f"{r['phases']['C']:.2f} | {len(r['gcc'])} | {gcc_cpu(r):.2f} | {top} "
                       f"| {r['load'].split()[0]} |")
    out.append("")
    for case, runs in results.items():
        if case in EXTRAS:
            continue
        cold, new = runs["cold"], runs[NEW]
        ph = cold["phases"]
        out.append(
            f"* {case} cold: Python {python_s(cold):.2f} s (train {ph['train']:.2f}, passes "
            f"{sum(ph[p] for p in bench_build.PASSES):.2f}, grouping "
            f"{ph['grouping']:.2f}, key {ph['key']:.2f}, integrator {ph['integrator']:.2f}) "
            f"and C {ph['C']:.2f} s, whose gcc runs took {gcc_cpu(cold):.2f} s of CPU: on "
            f"two idle cores at least {gcc_cpu(cold) / 2:.2f} s. The {new['vehicles']}-vehicle "
            f"train after it (its templates' kernels in the store: {new['kernels_found']} "
            f"found) compiled {len(new['gcc'])} files in {gcc_cpu(new):.2f} s of CPU.")
    a = results.get("against")
    if a:
        loads = [float(row["load"].split()[0]) for row in a["rows"]]
        out += ["", f"The cold build of main before this work (commit {a['rev']}) and of this "
                f"tree, alternating, {max(row['round'] for row in a['rows']) + 1} rounds, each "
                f"a fresh process and cache (bench_build.py's build; medians; load "
                f"{min(loads):.1f}-{max(loads):.1f}; CPU: the process and its compilers):",
                "", "| case | base total (s) | C (s) | CPU (s) | this tree total (s) | C (s) "
                "| CPU (s) | total | C | CPU |", "|---" * 10 + "|"]
        for case, base, new in against_medians(a):
            out.append(f"| {case} | {base['total']:.2f} | {base['C']:.2f} | {base['cpu']:.2f} "
                       f"| {new['total']:.2f} | {new['C']:.2f} | {new['cpu']:.2f} | "
                       f"x{new['total'] / base['total']:.2f} | x{new['C'] / base['C']:.2f} | "
                       f"x{new['cpu'] / base['cpu']:.2f} |")
        out += ["", "The Python phases are the same code in both trees: their share of the "
                "totals moved with the other sessions' load from build to build (each row of "
                "the txt), the C phase is what changed."]
    f = results.get("files")
    if f:
        out += ["", f"Each C file of the first case's fused program compiled alone (gcc CPU s, "
                f"load {f['load'].split()[0]}; its tables {f['data_bytes'] / 1e3:.0f} kB of "
                "bytes beside the dispatch file):", "",
                "| file | kB | -O2 | -O1 | -O0 | the library's flags |", "|---" * 6 + "|"]
        for name, row in f["files"].items():
            out.append(f"| {name} | {row['bytes'] / 1e3:.1f} | " + " | ".join(
                f"{row[o][0]:.2f}" for o in ("-O2", "-O1", "-O0"))
                + f" | {row['library'][0]:.2f} ({row['library_flags']}) |")
        out.append("| all | | " + " | ".join(
            f"{sum(row[o][0] for row in f['files'].values()):.2f}"
            for o in ("-O2", "-O1", "-O0", "library")) + " |")
        floor = f["floor"]["gcc -O2 with the kernels' flags"]
        out += ["", f"The floor of one gcc run here: {floor[0]:.3f} s of CPU "
                f"({floor[1]:.3f} s wall) for a one-line file with the kernels' flags; a "
                f"link {f['floor']['link of it'][1]:.3f} s."]
    r = results.get("runtime")
    if r:
        m, ref = r["medians"], r["medians"][next(iter(LEVELS))]
        out += ["", "The optimisation levels (residual kernels, Jacobian kernels, dispatch), "
                "one process, calls on one thread (CPU us, medians of interleaved rounds):",
                "", "| levels | gcc CPU (s) | daeF (us) | jacF (us) | integration CPU (s) "
                "| states identical |", "|---|---|---|---|---|---|"]
        for v in r["medians"]:
            out.append(f"| {v} | {r['compile_cpu_s'][v]:.2f} | {m[v]['daeF_cpu_us']:.0f} "
                       f"(x{m[v]['daeF_cpu_us'] / ref['daeF_cpu_us']:.2f}) | "
                       f"{m[v]['jacF_cpu_us']:.0f} "
                       f"(x{m[v]['jacF_cpu_us'] / ref['jacF_cpu_us']:.2f}) | "
                       f"{r['runs'][v]['cpu_s']:.2f} | {r['identical_states'][v]} |")
    return "\n".join(out)


def write_docs(path):
    """Replace the block between BEGIN and END in docs/architecture.md by ``render``."""
    results = json.loads(Path(path).read_text())
    text = DOC.read_text()
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    DOC.write_text(head + BEGIN + "\n" + render(results) + "\n" + END + tail)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["212-wedge", "212-lookup", "848-wedge"],
                    choices=tuple(bench_build.CASES))
    ap.add_argument("--files", action="store_true")
    ap.add_argument("--runtime", action="store_true")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--against", metavar="REV",
                    help="also the cold builds of commit REV and of this tree, alternating")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--no-builds", action="store_true",
                    help="only --files, --runtime, --profile (not the builds' rows)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--write-docs", action="store_true",
                    help="only write docs/architecture.md's block from OUT.json")
    ap.add_argument("--one", nargs=2, metavar=("CASE", "OTHER"), help=argparse.SUPPRESS)
    ap.add_argument("--files-of", metavar="CASE", help=argparse.SUPPRESS)
    ap.add_argument("--profile-of", metavar="CASE", help=argparse.SUPPRESS)
    ap.add_argument("--runtime-of", metavar="CASE", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one_cold(args.one[0], args.one[1] == "1")))
        return
    if args.files_of:
        print(json.dumps(files(args.files_of)))
        return
    if args.runtime_of:
        print(json.dumps(runtime(args.runtime_of)))
        return
    if args.profile_of:
        print(json.dumps(profile(args.profile_of)))
        return
    if args.write_docs:
        write_docs(args.out.with_suffix(".json"))
        return
    say(f"bench_build_cold ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load "
        f"{load()}; 2 shared cores)")
    results = {}
    for case in [] if args.no_builds else args.cases:
        with tempfile.TemporaryDirectory() as cache:
            runs = {}
            for label, other in (("cold", "0"), (NEW, "1")):
                at = load()
                runs[label] = in_process(["--one", case, other], cache)
                runs[label]["load"] = at
                report(case, label, runs[label])
        results[case] = runs
    if args.against:
        r = against(args.against, args.cases, args.rounds)
        results["against"] = r
        say(f"\ncold builds of {args.against} (base) and of this tree, alternating, "
            f"{args.rounds} rounds, each a fresh process and cache (wall s; CPU s of the "
            "process tree)")
        for row in r["rows"]:
            say(f"  round {row['round']} {row['tree']:9s} {row['case']:10s} total "
                f"{row['total']:6.2f} C {row['C']:5.2f} CPU {row['cpu']:6.2f}  load "
                f"{row['load']}")
        for case, base, new in against_medians(r):
            say(f"  {case}: medians base {base['total']:.2f} s (C {base['C']:.2f}, CPU "
                f"{base['cpu']:.2f}), this tree {new['total']:.2f} s (C {new['C']:.2f}, CPU "
                f"{new['cpu']:.2f}): x{new['total'] / base['total']:.2f} wall, "
                f"x{new['cpu'] / base['cpu']:.2f} CPU")
    if args.files:
        case = args.cases[0]
        at = load()
        with tempfile.TemporaryDirectory() as cache:
            r = in_process(["--files-of", case], cache)
        r["load"] = at
        results["files"] = r
        say(f"\n{case}: each C file compiled alone (CPU s of gcc; load {at} at the start)")
        say(f"  {'file':26s} {'kB':>7s} {'-O2':>6s} {'-O1':>6s} {'-O0':>6s} {'library':>8s}")
        for name, row in r["files"].items():
            say(f"  {name:26s} {row['bytes'] / 1e3:7.1f} " + " ".join(
                f"{row[o][0]:6.2f}" for o in ("-O2", "-O1", "-O0"))
                + f" {row['library'][0]:8.2f}  ({row['library_flags']})")
        for o in ("-O2", "-O1", "-O0", "library"):
            say(f"  all files {o}: CPU {sum(row[o][0] for row in r['files'].values()):.2f} s")
        for name, (cpu, wall) in r["floor"].items():
            say(f"  floor: {name}: " + (f"CPU {cpu:.3f} s, " if cpu is not None else "")
                + f"wall {wall:.3f} s")
    if args.runtime:
        case = args.cases[0]
        at = load()
        with tempfile.TemporaryDirectory() as cache:
            r = in_process(["--runtime-of", case], cache)
        results["runtime"] = r
        m, ref = r["medians"], r["medians"][next(iter(LEVELS))]
        say(f"\n{case}: the library at each optimisation level (residual kernels, Jacobian "
            f"kernels, dispatch) in one process (load {at} at the start); calls on one "
            f"thread, CPU us, medians of {len(r['calls']) // len(LEVELS)} interleaved rounds")
        for v in LEVELS:
            run = r["runs"][v]
            say(f"  {v:18s} gcc CPU {r['compile_cpu_s'][v]:5.2f} s; daeF "
                f"{m[v]['daeF_cpu_us']:5.0f} us (x{m[v]['daeF_cpu_us'] / ref['daeF_cpu_us']:.2f})"
                f", jacF {m[v]['jacF_cpu_us']:5.0f} us "
                f"(x{m[v]['jacF_cpu_us'] / ref['jacF_cpu_us']:.2f}); integration "
                f"{run['steps']} steps, CPU {run['cpu_s']:.2f} s, wall {run['wall_s']:.2f} s "
                f"(load {run['load']}); states identical to the first: "
                f"{r['identical_states'][v]}")
    if args.profile:
        case = args.cases[0]
        with tempfile.TemporaryDirectory() as cache:
            text = in_process(["--profile-of", case], cache)
        results["profile"] = text
        say(f"\n{case}: cProfile of the Python phases (train, passes, key, grouping)")
        say(text)
    write_results(args.out, lines, results)


if __name__ == "__main__":
    main()
