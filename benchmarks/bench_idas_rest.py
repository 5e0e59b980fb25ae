"""Issue 22: where a pneumatic step's time goes besides the residual, natively, and what the
integrator's settings and the layout of the unknowns could cut.

    PYTHONPATH=. python benchmarks/bench_idas_rest.py [--window S] [--parts profile,outputs,
        options,ordering,whole] [--rounds N] [--whole JSON] [--whole-cases emergency,
        full-service] [--out PATH] [--write-docs]

The 212-vehicle emergency stop with ``brake="pneumatic"`` (``ltd run emergency-braking
--brake pneumatic``: the study's train, its 10 ms grid and ``rigs.TOLERANCES``), the
first ``--window`` seconds (default 20) from the command, the model from the whole-model
cache as ``ltd run`` loads it.  CPU time of this process; the machine is shared, so the
load average is printed beside every run.  Parts:

* ``profile``: one run sampled by ``perf record --call-graph dwarf`` (perf attached to
  this process after the integrator is built, so only the integration is sampled); each
  sample's call stack is put into one part of a step (residual, Jacobian, the Newton
  matrix, csparse's factorisation and solves, IDAS's own work, CasADi's integrator;
  :data:`PARTS`), and its share times the run's CPU time per step gives us per step;
  then the shared objects and their heaviest symbols (self time).  perf's sampling adds
  its own cost to the run (the unprofiled run before it is printed for comparison).
* ``outputs``: the same window on the study's 10 ms grid and on every tenth of its times,
  alternated:
  IDAS interpolates its output times without stopping at them, so the two runs must take
  the same steps and agree to the bit at the common times; the CPU difference is the
  output handling's cost per output time.
* ``options``: CasADi's IDAS options that change how IDAS steps (``max_multistep_order``,
  ``nonlin_conv_coeff``, ``cj_scaling``), each run beside the current setting, ``--rounds``
  times alternated: steps, residual evaluations, Newton iterations, setups, CPU, and how
  far the window's end state is from the current setting's (scaled states) and its
  largest coupler force.  A setting that moves the trajectory moves the validated
  pneumatic results (docs/results/pneumatic_brake.json) by the solver's scatter.
* ``ordering``: the Newton matrix ``cj I - J`` at the window's end state, csparse's
  natural-order LU fill (L + U, scipy's ``splu`` with the natural order and the diagonal
  pivots, as csparse's small pivot tolerance keeps them) and its factorisation and solve
  timed alone (``bench_pneumatic_profile.time_linear_solver``) in the compiler's layout,
  in the fill-reducing orderings scipy has, and in the best order of a wagon's states
  repeated along the train (a greedy search over moves of one state within the block).
* ``whole``: the validated runs themselves (``benchmarks/plot_pneumatic.run``'s: the
  emergency's 80 s and the full service's 100 s, on their 50 ms grid) with each setting
  of ``--whole`` (default ``max_multistep_order`` 2) beside the current one: steps, CPU,
  the braking distance and the largest coupler force against
  docs/results/pneumatic_brake.json.

Writes ``--out``.txt and .json (default benchmarks/results/bench_idas_rest; the committed
runs: bench_idas_rest.json without the part 'whole', bench_idas_rest_whole.json with it
alone).  ``--write-docs`` writes docs/architecture.md's block "The rest of a step,
natively" from those two files and bench_idas_rest_fused.json (the part 'profile' of the
fused program on two threads; :func:`render_docs`) and runs nothing.  The part
'ordering' finds the wagon block in flatten's order (a block starts at a wagon's
``brk.valve.x``): it compiles the study's train in that order itself (the state order's
window 1), and adds the compiler's state order as a row; its committed run with that row
is bench_idas_rest_ordering.json (the docs' table of orderings is that file's).
"""

import argparse
import collections
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.sparse.csgraph import reverse_cuthill_mckee

sys.path.insert(0, str(Path(__file__).parent))
import bench_pneumatic_profile as bp  # noqa: E402
import ltdmodel.studies  # noqa: E402
from ltdmodel.components.train.record import built  # noqa: E402
from ltdmodel.studies import emergency_braking, rigs  # noqa: E402

import ltdmodel as ltd  # noqa: E402
from ltdmodel.compiler import ordering as state_ordering  # noqa: E402
from ltdmodel.solvers.simulate import integrator  # noqa: E402

#: the study's build (gear, wagons, speed, command, brake) as ``ltd run`` keys its cache
BUILD = ("wedge", None, 79.6, "emergency", "pneumatic")
PERF_HZ = 999  # samples per second
#: the settings ``options`` compares with the current one (CasADi's IDAS option names)
VARIANTS = ({"max_multistep_order": 4}, {"max_multistep_order": 3},
            {"max_multistep_order": 2}, {"max_multistep_order": 1}, {"nonlin_conv_coeff": 0.5},
            {"nonlin_conv_coeff": 0.2}, {"cj_scaling": False})

lines = []


def say(text):
    print(text, flush=True)
    lines.append(text)


def load():
    return os.getloadavg()[0]


def study_model():
    """(train record, compiled model) of the study, from the whole-model cache."""
    train, model, _ = built(("emergency-braking", *BUILD),
                            lambda: emergency_braking.build(*BUILD), (ltdmodel.studies,))
    return train, model


def grid(window, dt=rigs.DT):
    return np.linspace(0.0, window, int(round(window / dt)) + 1)


def run(model, t, **extra):
    return ltd.simulate(model, t, progress=False, **{**rigs.TOLERANCES, **extra})


def counts(res):
    s = res.stats
    return {"steps": s["nsteps"], "nre": s["nfevals"], "nni": s["nniters"],
            "setups": s["nlinsetups"], "netf": s["netfails"], "ncfn": s["nncfails"],
            "cpu_s": res.cpu_time, "us_per_step": 1e6 * res.cpu_time / s["nsteps"],
            "wall_s": res.wall_time, "wall_us_per_step": 1e6 * res.wall_time / s["nsteps"]}


# ---- profile ----------------------------------------------------------------------------

#: the pseudo-frame :func:`parse_perf_script` puts first in a sample of another thread
#: than the process's main thread (the fused program's worker)
WORKER = "[worker thread]"


def on_worker(stack):
    return stack[0] == WORKER


def waits(stack):
    """In the fused program's wait (its spin loop, sched_yield, the condition variable)."""
    return in_library(stack) and any(re.search(r"_wait\b|sched_yield", f.split(" [")[0])
                                     for f in stack)


#: the parts of a step, in the order printed: (part, test on the sample's call stack, a
#: tuple of "symbol [object]" frames from the root): the first part whose test holds
PARTS = (
    ("worker thread: the fused program's tasks", lambda s: on_worker(s) and not waits(s)),
    ("worker thread: waiting for a job or a phase (spin, yield, sleep)", on_worker),
    ("residual: waiting for the worker at a phase's end", lambda s: has(s, "resF")
     and waits(s)),
    ("residual: compiled library", lambda s: has(s, "resF") and in_library(s)),
    ("residual: CasADi's call (timers, interrupt check)", lambda s: has(s, "resF")),
    ("Jacobian: waiting for the worker at a phase's end", lambda s: has(s, "calc_jacF")
     and waits(s)),
    ("Jacobian: compiled library", lambda s: has(s, "calc_jacF") and in_library(s)),
    ("Jacobian: CasADi's call", lambda s: has(s, "calc_jacF")),
    ("Newton matrix: Jacobian copied into the LU's pattern (casadi_copy_block)",
     lambda s: has(s, "casadi_copy_block")),
    ("LU factorisation: cs_lu", lambda s: has(s, "cs_lu ")),
    ("LU factorisation: the old L and U freed (cs_nfree)", lambda s: has(s, "cs_nfree")),
    ("LU factorisation: CasADi's NaN/inf check of the matrix (Sparsity::nnz per entry)",
     lambda s: has(s, "CsparseInterface::nfact")),
    ("Newton matrix: the rest of psetupF (cj on the diagonal)",
     lambda s: has(s, "psetupF")),
    ("LU solves: csparse (cs_lsolve, cs_usolve, cs_ipvec)",
     lambda s: has(s, "CsparseInterface::solve")),
    ("LU solves: CasADi's copies and cj scaling", lambda s: has(s, "lsolveF")),
    ("IDAS: error weights (IDAEwtSet)", lambda s: has(s, "IDAEwtSet")),
    ("IDAS: interpolation to the output times (IDAGetSolution)",
     lambda s: has(s, "IDAGetSolution")),
    ("IDAS: WRMS norms (error test, convergence)", lambda s: leaf(s, "N_VWrmsNorm")),
    ("IDAS: other vector operations (predictor, corrections)",
     lambda s: has(s, "IDASolve") and leaf(s, ("N_V", "Vaxpy", "VLin", "VSum", "VDiff",
                                               "VScale", "SUNR"))),
    ("IDAS: its own code (IDAStep, IDASolve)", lambda s: has(s, "IDASolve")),
    ("CasADi integrator: reset, calc_ic", lambda s: has(s, "IdasInterface::reset")),
    ("CasADi integrator: outputs (copies, first touch of the output buffer)",
     lambda s: has(s, "Integrator::eval")),
    ("outside the integrator (Python, perf attaching)", lambda s: True),
)


def has(stack, name):
    return any(name in f for f in stack)


def leaf(stack, prefixes):
    return stack[-1].startswith(prefixes)


def in_library(stack):
    return any(f.endswith("[ltd]") for f in stack)


def parse_perf_script(text, pid=None):
    """Call stacks (root first) of ``perf script -F comm,tid,ip,sym,dso`` output, each
    frame "symbol [object]", the model's library as object "ltd"; a sample of a thread
    other than ``pid``'s main thread starts with the frame :data:`WORKER`."""
    stacks, cur = [], None
    for line in text.splitlines():
        if not line.strip():
            if cur:
                stacks.append(tuple(reversed(cur)))
            cur = None
        elif not line[0].isspace():
            tid = re.search(r"\s(\d+)\s*$", line)
            cur = []
            if pid is not None and tid and int(tid.group(1)) != pid:
                cur.append(WORKER)
        elif cur is not None:
            parts = line.split(None, 1)
            if len(parts) < 2:
                continue
            m = re.match(r"(.*?) \((.*)\)$", parts[1])
            name, obj = (m.group(1), Path(m.group(2)).name) if m else (parts[1], "?")
            name = re.sub(r"\+0x[0-9a-f]+$", "", name)
            if obj.startswith("ltd_"):
                obj = "ltd"
            cur.append(f"{name} [{obj}]")
    if cur:
        stacks.append(tuple(reversed(cur)))
    # the thread's pseudo-frame (appended first) belongs at the root
    return [(WORKER, *st[:-1]) if st and st[-1] == WORKER else st for st in stacks]


def self_frame(stack):
    """The sample's own frame, named by the object its code is in: a function inlined into
    another ("[inlined]") counts under its caller's object."""
    obj = next((f.rsplit(" [", 1)[1] for f in reversed(stack)
                if not f.endswith("[inlined]")), "?]")
    return f"{stack[-1].rsplit(' [', 1)[0]} [{obj}"


def part_of(stack):
    return next(name for name, test in PARTS if test(stack))


def perf_run(model, t):
    """One run sampled by perf: (Result, call stacks), or (Result, None) without perf."""
    perf = shutil.which("perf")
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        if perf is None:
            return run(model, t), None
        p = subprocess.Popen([perf, "record", "-F", str(PERF_HZ), "--call-graph",
                              "dwarf,16384", "-p", str(os.getpid()), "-o", data],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(2.0)  # perf attached
        res = run(model, t)
        p.send_signal(signal.SIGINT)
        p.wait()
        out = subprocess.run([perf, "script", "-i", data, "-F", "comm,tid,ip,sym,dso"],
                             capture_output=True, text=True)
    return res, parse_perf_script(out.stdout, os.getpid()) or None


def profile(model, window):
    t = grid(window)
    integrator(model, t, **rigs.TOLERANCES)  # built before perf attaches
    plain = run(model, t)
    load_plain = load()
    say(f"profile: the first {window:g} s, unprofiled: {counts(plain)['steps']:,} steps, CPU "
        f"{plain.cpu_time:.2f} s = {counts(plain)['us_per_step']:.0f} us per step, load "
        f"{load():.2f}")
    res, stacks = perf_run(model, t)
    if stacks is None:
        say("  perf is not available (or perf_event_paranoid forbids it): no profile")
        return {"plain": counts(plain)}
    c = counts(res)
    n, us = len(stacks), c["us_per_step"] / len(stacks)
    say(f"  sampled by perf ({PERF_HZ} Hz, dwarf call stacks): {n:,} samples, CPU "
        f"{res.cpu_time:.2f} s = {c['us_per_step']:.0f} us per step, load {load():.2f}; "
        "us per step (share of the samples):")
    worker = sum(on_worker(s) for s in stacks)
    say(f"  wall {res.wall_time:.2f} s = {c['wall_us_per_step']:.0f} us per step; samples of "
        f"the main thread {n - worker:,} ({1e6 * (n - worker) / PERF_HZ / c['steps']:.0f} us "
        f"per step at {PERF_HZ} Hz), of the worker thread {worker:,}")
    parts = collections.Counter(part_of(s) for s in stacks)
    own = collections.defaultdict(collections.Counter)  # part -> its self frames
    for st in stacks:
        own[part_of(st)][self_frame(st)] += 1
    rows = []
    for name, _ in PARTS:
        k = parts.get(name, 0)
        top = [{"symbol": f, "us_per_step": v * us} for f, v in own[name].most_common(3)]
        rows.append({"part": name, "samples": k, "share": k / n, "us_per_step": k * us,
                     "symbols": top})
        say(f"    {k * us:6.1f} us  {100 * k / n:5.1f} %  {name}" + (
            "  (" + ", ".join(f"{x['symbol'][:50]} {x['us_per_step']:.1f}" for x in top) + ")"
            if k else ""))
    objects = collections.Counter(self_frame(s).rsplit(" [", 1)[1][:-1] for s in stacks)
    symbols = collections.Counter(self_frame(s) for s in stacks)
    say("  self time by shared object (us per step, share), the heaviest symbols in each:")
    by_object = []
    for obj, k in objects.most_common():
        syms = [(f, v) for f, v in symbols.most_common() if f.endswith(f"[{obj}]")][:8]
        by_object.append({"object": obj, "share": k / n, "us_per_step": k * us,
                          "symbols": [{"symbol": f.rsplit(" [", 1)[0], "share": v / n,
                                       "us_per_step": v * us} for f, v in syms]})
        if k / n < 0.002:
            continue
        say(f"    {k * us:6.1f} us {100 * k / n:5.1f} %  {obj}: " + ", ".join(
            f"{f.rsplit(' [', 1)[0][:60]} {v * us:.1f}" for f, v in syms if v / n >= 0.001))
    return {"plain": counts(plain), "profiled": c, "samples": n,
            "worker_samples": worker, "load": [load_plain, load()], "parts": rows,
            "objects": by_object}


def markdown_rows(prof):
    """The rows of docs/architecture.md section 5's table of a step's parts (us per step and
    share of perf's samples), generated from the committed JSON's ``profile``
    (tests/docs/test_quoted_results.py checks them)."""
    return [f"| {r['part']} | {r['us_per_step']:.1f} | {100 * r['share']:.1f} % |"
            for r in prof["parts"]]


def _us(prof, *starts):
    """us per step and share of the profile's parts whose names start with ``starts``."""
    rows = [r for r in prof["parts"] if r["part"].startswith(starts)]
    return sum(r["us_per_step"] for r in rows), sum(r["share"] for r in rows)


#: the profile's parts that are CasADi's own code around the compiled calls and csparse
GLUE = ("residual: CasADi", "Jacobian: CasADi", "Newton matrix", "LU factorisation: CasADi",
        "LU factorisation: the old", "LU solves: CasADi")


def doc_fragments(d):
    """The phrases docs/architecture.md section 5 quotes from the committed JSON ``d``
    (tests/docs/test_quoted_results.py checks each is there)."""
    prof, out = d["profile"], []
    p, q = prof["plain"], prof["profiled"]
    out.append(f"{p['steps']:,} steps, {p['cpu_s']:.2f} s CPU unprofiled "
               f"({p['us_per_step']:.0f} us per step) and {q['cpu_s']:.2f} s sampled "
               f"({prof['samples']:,} samples)")
    ida, ida_share = _us(prof, "IDAS")
    glue, glue_share = _us(prof, *GLUE)
    out.append(f"IDAS's own work {ida:.0f} us per step ({100 * ida_share:.1f} %)")
    out.append(f"CasADi's code around the calls {glue:.0f} us ({100 * glue_share:.1f} %)")
    per_out = (_us(prof, "IDAS: interpolation", "CasADi integrator: outputs")[0]
               * p["steps"] / (d["window_s"] / rigs.DT))
    out.append(f"about {per_out:.0f} us per output time")
    o = d["outputs"]
    out.append(f"bit-identical at the common times in {sum(r['identical'] for r in o)} of "
               f"{len(o)} pairs")
    out.append("by difference " + " and ".join(f"{r['us_per_output_time']:.0f}" for r in o)
               + " us per output time")
    base = [r for r in d["options"] if not r["option"]]
    for extra in VARIANTS:
        mine = [r for r in d["options"] if r["option"] == extra]
        if not mine:
            continue
        (k, v), = extra.items()
        cpu = np.mean([r["cpu_s"] for r in mine]) / np.mean([r["cpu_s"] for r in base])
        out.append(f"`{k}` {v}: CPU {cpu:.3f}x, steps {mine[0]['steps'] / base[0]['steps']:.3f}x")
    return out


def ordering_rows(d):
    """The rows of the table of orderings (L + U, csparse's factorisation and solve)."""
    return [f"| {r['order']} | {r['lu_nnz']:,} | {r['factor_us']:.0f} | {r['solve_us']:.1f} |"
            for r in d["ordering"]["rows"]]


def whole_rows(rows):
    """The rows of the table of the whole validated runs with and without a setting."""
    out = []
    for r in rows:
        t_end = bp.T_END[r["case"]]
        setting = ", ".join(f"`{k}` {v}" for k, v in r["option"].items()) or "current"
        out.append(f"| {r['case']} | {setting} | {r['steps']:,} | {r['cpu_s']:.2f} | "
                   f"{t_end / r['cpu_s']:.1f}x | {r['us_per_step']:.0f} | "
                   f"{r['braking_distance_m']:.2f} | {r['max_coupler_force_kN']:.1f} "
                   f"({r['max_force_vehicle']}) |")
    return out


# ---- the docs' block --------------------------------------------------------------------

DOC = Path(__file__).parents[1] / "docs" / "architecture.md"
BEGIN, END = "<!-- bench_idas_rest:begin -->", "<!-- bench_idas_rest:end -->"
RESULTS = Path(__file__).parent / "results" / "bench_idas_rest.json"
RESULTS_WHOLE = Path(__file__).parent / "results" / "bench_idas_rest_whole.json"


def render_docs(d, whole_runs, fused=None, orders=None):
    """docs/architecture.md section 5's block "The rest of a step, natively" from the
    committed JSON ``d`` (bench_idas_rest.json) and the part 'whole''s rows
    (bench_idas_rest_whole.json)."""
    f = doc_fragments(d)
    orders = orders or d  # the part 'ordering' of its own run, else of d's
    o = orders["ordering"]
    options = [x for x in f if x.startswith("`")]
    loads = [r["load"] for r in d["options"]] + [r["load"] for r in o["rows"]]
    return "\n".join([
        "(Generated from benchmarks/results/bench_idas_rest.json, "
        "bench_idas_rest_whole.json, bench_idas_rest_ordering.json and "
        "bench_idas_rest_fused.json by `PYTHONPATH=. python benchmarks/bench_idas_rest.py "
        f"--write-docs`; the shared 2-core machine at a load average of {min(loads):.1f}-"
        f"{max(loads):.1f}; CPU time of the process, the MX path on one thread but for the "
        "orderings (csparse alone) and the fused program's profile.)",
        "",
        f"*The profile*, the emergency's first {d['window_s']:g} s ({d['nx']:,} unknowns): "
        f"{f[0]}, perf's call stacks put into the parts of a step:",
        "",
        "| part of a step | us per step | share of the samples |",
        "|---|---|---|",
        *markdown_rows(d["profile"]),
        "",
        f"Of that, {f[1]} and {f[2]}. *The output grid*: in the profile "
        f"{f[3]} (IDAS's interpolation and CasADi's copies); the study's 10 ms grid against "
        f"every tenth of its times, alternated: {f[4]}, {f[5]}.",
        "",
        "*IDAS's options*, each beside the current setting in the same window (mean of "
        f"{len([r for r in d['options'] if not r['option']])} rounds): " + "; ".join(options)
        + ".",
        "",
        f"*Orderings* of the Newton matrix at {d['window_s']:g} s ({o['n']:,} unknowns, "
        f"{o['nnz']:,} non-zeros), csparse's natural-order LU of each (the least of three "
        "timings alone); the best wagon block: " + ", ".join(o["best_block"]) + ":",
        "",
        "| order | L + U | factorisation (us) | solve (us) |",
        "|---|---|---|---|",
        *ordering_rows(orders),
        "",
        "*The whole validated runs* (`plot_pneumatic.run`'s: 50 ms grid), with and without "
        "a setting:",
        "",
        "| case | setting | steps | CPU (s) | real time / CPU | us per step | distance (m) "
        "| largest force (kN, vehicle) |",
        "|---|---|---|---|---|---|---|---|",
        *whole_rows(whole_runs),
        *([""] + render_fused(fused) if fused else []),
    ])


RESULTS_FUSED = Path(__file__).parent / "results" / "bench_idas_rest_fused.json"
RESULTS_ORDERING = Path(__file__).parent / "results" / "bench_idas_rest_ordering.json"


def render_fused(d):
    """The block's part of the fused program's two-thread step (bench_idas_rest_fused.json:
    ``--parts profile`` after the fused program and the compiler's state order)."""
    prof = d["profile"]
    p, q, n, w = prof["plain"], prof["profiled"], prof["samples"], prof["worker_samples"]
    return [
        f"*The fused program on two threads* (the same window after it and the compiler's "
        f"state order, `--parts profile --out benchmarks/results/bench_idas_rest_fused`; "
        f"load average {min(prof['load']):.1f}-{max(prof['load']):.1f}): {p['steps']:,} "
        f"steps, unprofiled {p['cpu_s']:.2f} s CPU of both threads ({p['us_per_step']:.0f} "
        f"us per step) in {p['wall_s']:.2f} s wall ({p['wall_us_per_step']:.0f} us per "
        f"step); sampled {q['cpu_s']:.2f} s CPU, {n:,} samples, {n - w:,} of the main "
        f"thread ({1e6 * (n - w) / PERF_HZ / q['steps']:.0f} us per step) and {w:,} of the "
        "worker; CPU us per step of both threads:",
        "",
        "| part of a step | us per step | share of the samples |",
        "|---|---|---|",
        *markdown_rows(prof),
        "",
        "Summed: " + "; ".join(f"{label} {_us(prof, *starts)[0]:.0f} us "
                               f"({100 * _us(prof, *starts)[1]:.1f} %)"
                               for label, starts in FUSED_SUMS) + ".",
    ]


#: the sums render_fused quotes: (label, the parts' name prefixes)
FUSED_SUMS = (
    ("the worker thread", ("worker",)),
    ("the residual on the main thread", ("residual",)),
    ("the Jacobian on the main thread", ("Jacobian",)),
    ("the Newton matrix and its factorisation (CasADi's copy and NaN check, csparse)",
     ("Newton matrix", "LU factorisation")),
    ("the solves", ("LU solves",)),
    ("IDAS's own work", ("IDAS",)),
    ("CasADi's integrator and the rest", ("CasADi integrator", "outside")))


def write_docs():
    """Replace the block between BEGIN and END in docs/architecture.md."""
    d = json.loads(RESULTS.read_text())
    whole_runs = json.loads(RESULTS_WHOLE.read_text())["whole"]
    fused = json.loads(RESULTS_FUSED.read_text())
    orders = json.loads(RESULTS_ORDERING.read_text())
    text = DOC.read_text()
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    DOC.write_text(head + BEGIN + "\n" + render_docs(d, whole_runs, fused, orders) + "\n" + END
                   + tail)


# ---- outputs ----------------------------------------------------------------------------

def outputs(model, window, rounds):
    """The study's 10 ms grid against 100 ms, alternated: steps, CPU, equality."""
    t_fine = grid(window)
    t_coarse = t_fine[::10]  # the same times to the bit (linspace's own would differ by ulps)
    rows = []
    for _ in range(rounds):
        fine, coarse = run(model, t_fine), run(model, t_coarse)
        same = (fine.stats["nsteps"] == coarse.stats["nsteps"]
                and np.array_equal(fine.x[:, ::10], coarse.x))
        extra = 1e6 * (fine.cpu_time - coarse.cpu_time) / (len(t_fine) - len(t_coarse))
        rows.append({"fine": counts(fine), "coarse": counts(coarse), "identical": bool(same),
                     "us_per_output_time": extra, "load": load()})
        say(f"outputs: {len(t_fine):,} output times {fine.cpu_time:.2f} s CPU, {len(t_coarse):,}"
            f" {coarse.cpu_time:.2f} s; steps {fine.stats['nsteps']:,} / "
            f"{coarse.stats['nsteps']:,}, the common times bit-identical: {same}; "
            f"{extra:.0f} us per extra output time, load {load():.2f}")
    return rows


# ---- options ----------------------------------------------------------------------------

def options(train, model, window, rounds):
    t = grid(window)
    names = train.coupling_force_names()
    rows, ref = [], None
    for k in range(rounds):
        for extra in ({}, *VARIANTS):
            res = run(model, t, **extra)
            ref = res if ref is None else ref
            F = np.max(np.abs(np.vstack([res[n] for n in names])))
            dx = np.max(np.abs(res.x[:, -1] - ref.x[:, -1]) / model.state_nominal)
            row = {"round": k, "option": extra, **counts(res), "max_force_kN": F / 1e3,
                   "identical": bool(np.array_equal(res.x, ref.x)), "max_dxs_end": dx,
                   "load": load()}
            rows.append(row)
            say(f"options {json.dumps(extra) if extra else 'current':28s} steps "
                f"{row['steps']:6,} nre/nni/setups per step {row['nre'] / row['steps']:.2f} / "
                f"{row['nni'] / row['steps']:.2f} / {row['setups'] / row['steps']:.3f} netf "
                f"{row['netf']:4d} ncfn {row['ncfn']:4d}; CPU {row['cpu_s']:5.2f} s "
                f"({row['us_per_step']:4.0f} us/step); largest force {F / 1e3:6.1f} kN, "
                f"end state off by {dx:.1e} (scaled); load {row['load']:.2f}")
    summary = []
    for extra in ({}, *VARIANTS):
        mine = [r for r in rows if r["option"] == extra]
        summary.append({"option": extra, "cpu_s": [r["cpu_s"] for r in mine],
                        "steps": mine[0]["steps"]})
    base = np.mean(summary[0]["cpu_s"])
    for s in summary[1:]:
        say(f"  {json.dumps(s['option']):28s} CPU {np.mean(s['cpu_s']) / base:.3f}x the "
            f"current setting's (mean of {len(s['cpu_s'])}), steps "
            f"{s['steps'] / summary[0]['steps']:.3f}x")
    return rows


# ---- ordering ---------------------------------------------------------------------------

def structural(A):
    """A's pattern (every stored entry, a zero at this state too) with values that cancel
    nowhere: 1 on the diagonal, 1e-3 elsewhere."""
    S = sp.csc_matrix(A, copy=True)
    S.data[:] = 1e-3
    S.setdiag(1.0)
    return S


def lu_fill(A):
    """Non-zeros of L + U (the diagonal once) of the natural-order LU with diagonal pivots,
    structurally, as csparse's."""
    lu = sla.splu(structural(A), permc_spec="NATURAL", diag_pivot_thresh=0.0)
    return lu.L.nnz + lu.U.nnz - A.shape[0]


def wagon_blocks(names):
    """Each state's role (its name without the vehicle numbers) and block: a block starts at
    each wagon's first brake state ("brk{k}.valve.x"), the compiler's per-vehicle layout."""
    roles = [re.sub(r"\d+", "", n) for n in names]
    block = np.cumsum([r == "brk.valve.x" for r in roles])
    return roles, block


def block_order(roles, block, order):
    """The permutation that orders each block's states as ``order`` (roles); a role not
    in it first, in the compiler's order; equal roles (a pipe's two cells) keep theirs."""
    rank = {r: i for i, r in enumerate(order)}
    return np.array(sorted(range(len(roles)),
                           key=lambda i: (block[i], rank.get(roles[i], -1), i)))


def best_block_order(A, roles, block):
    """A greedy search: move one role of a wagon's block elsewhere in it while the fill
    falls (the same order in every wagon)."""
    of_block = collections.defaultdict(list)
    for r, b in zip(roles, block):
        of_block[b].append(r)
    wagon = collections.Counter(tuple(dict.fromkeys(v)) for v in of_block.values())
    order = list(wagon.most_common(1)[0][0])  # the roles of the commonest block: a wagon
    fill = lu_fill(A[block_order(roles, block, order)][:, block_order(roles, block, order)])
    better = True
    while better:
        better = False
        for i in range(len(order)):
            for j in range(len(order)):
                cand = order[:i] + order[i + 1:]
                cand.insert(j, order[i])
                p = block_order(roles, block, cand)
                f = lu_fill(A[p][:, p])
                if f < fill:
                    order, fill, better = cand, f, True
    return order, fill


def csparse_dm(B):
    import casadi as ca

    B = sp.csc_matrix(B)
    B.sort_indices()
    return ca.DM(ca.Sparsity(B.shape[0], B.shape[1], B.indptr.astype(int).tolist(),
                             B.indices.astype(int).tolist()), B.data)


def flatten_order_model():
    """The study's model in flatten's order (the state order's window 1), the layout the
    block search reads (a wagon's block starts at its brk.valve.x)."""
    default, state_ordering.WINDOW = state_ordering.WINDOW, 1
    try:
        return ltd.compile(emergency_braking.build(*BUILD))
    finally:
        state_ordering.WINDOW = default


def ordering(model, window, rounds):
    model = flatten_order_model()
    res = run(model, grid(window))
    xs = res.x[:, -1] / model.state_nominal
    cj = 2.0 / (window / res.stats["nsteps"])  # alpha / h of a typical step (order ~2)
    M = bp.newton_matrix(model, xs, model.parameter_vector(), window, cj)
    r, c = M.sparsity().get_triplet()
    A = sp.csc_matrix((np.array(M.nonzeros()), (r, c)), shape=M.shape)
    roles, block = wagon_blocks(model.state_names)
    order, _ = best_block_order(A, roles, block)
    n = A.shape[0]
    S = structural(A)  # the orderings of the pattern, not of the values at this state
    perms = {"the compiler's layout": np.arange(n),
             "reverse Cuthill-McKee": reverse_cuthill_mckee(sp.csr_matrix(S + S.T),
                                                           symmetric_mode=True)}
    for spec in ("MMD_AT_PLUS_A", "COLAMD"):
        perms[spec] = sla.splu(S, permc_spec=spec, diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True}).perm_c
    perms["best wagon block order"] = block_order(roles, block, order)
    pr, pc = S.nonzero()
    perms["the compiler's state order (ordering.py)"] = \
        state_ordering.windowed_minimum_degree(pr, pc, n)
    say(f"ordering: Newton matrix at {window:g} s, {n:,} unknowns, {A.nnz:,} non-zeros; best "
        f"wagon block: {', '.join(order)}")
    rows = []
    for name, p in perms.items():
        B = A[p][:, p]
        times = [bp.time_linear_solver(csparse_dm(B)) for _ in range(rounds)]
        fact, solve = min(f for f, _ in times), min(s for _, s in times)
        rows.append({"order": name, "lu_nnz": lu_fill(B), "factor_us": fact,
                     "solve_us": solve, "load": load()})
        say(f"  {name:24s} L+U {rows[-1]['lu_nnz']:7,}  csparse factorisation {fact:7.0f} us, "
            f"solve {solve:6.1f} us (least of {rounds}), load {load():.2f}")
    return {"n": n, "nnz": int(A.nnz), "best_block": order, "rows": rows}


# ---- whole runs ---------------------------------------------------------------------------

COMMITTED = Path(__file__).parents[1] / "docs" / "results" / "pneumatic_brake.json"
WHOLE_DT = 0.05  # s: the grid of the validated runs (plot_pneumatic.run)


def whole(cases, settings):
    """The validated pneumatic runs with each of ``settings`` (the current one first)."""
    import plot_pneumatic

    committed = json.loads(COMMITTED.read_text())
    rows = []
    for case in cases:
        train, t_end = plot_pneumatic.build(case, "pneumatic", None)
        model = ltd.compile(train)
        ref = committed[case]["pneumatic"]
        for extra in ({}, *settings):
            _, res, _ = rigs.run_braking(train, t_end=t_end, dt=WHOLE_DT, model=model, **extra)
            a = rigs.analyse(train, res, t_cmd=0.0)
            row = {"case": case, "option": extra, **counts(res),
                   "braking_distance_m": a["braking_distance_m"],
                   "max_coupler_force_kN": a["max_coupler_force_kN"],
                   "max_force_vehicle": a["max_force_vehicle"], "load": load()}
            rows.append(row)
            say(f"whole {case} {json.dumps(extra) if extra else 'current':28s} steps "
                f"{row['steps']:6,} CPU {row['cpu_s']:6.2f} s ({t_end / row['cpu_s']:.1f}x real "
                f"time, {row['us_per_step']:.0f} us/step); distance "
                f"{row['braking_distance_m']:.2f} m (committed {ref['braking_distance_m']:.2f}),"
                f" largest force {row['max_coupler_force_kN']:.1f} kN behind vehicle "
                f"{row['max_force_vehicle']} (committed {ref['max_coupler_force_kN']:.1f}, "
                f"{ref['max_force_vehicle']}); load {row['load']:.2f}")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=float, default=20.0, help="s simulated from the command")
    ap.add_argument("--parts", default="profile,outputs,options,ordering,whole")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--whole", default='[{"max_multistep_order": 2}]',
                    help="JSON list of the settings of the part 'whole'")
    ap.add_argument("--whole-cases", default="emergency,full-service")
    ap.add_argument("--out", default="benchmarks/results/bench_idas_rest")
    ap.add_argument("--write-docs", action="store_true",
                    help="write docs/architecture.md's block 'The rest of a step, natively' "
                         "from the committed JSON, run nothing")
    a = ap.parse_args()
    if a.write_docs:
        return write_docs()
    say(f"bench_idas_rest ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{os.cpu_count()} cores, shared; load {load():.2f} at the start): the 212-vehicle "
        f"emergency, pneumatic brake, the first {a.window:g} s; CPU time of this process")
    train, model = study_model()
    out = {"window_s": a.window, "nx": model.nx}
    parts = a.parts.split(",")
    for name, job in (("profile", lambda: profile(model, a.window)),
                      ("outputs", lambda: outputs(model, a.window, a.rounds)),
                      ("options", lambda: options(train, model, a.window, a.rounds)),
                      ("ordering", lambda: ordering(model, a.window, 3)),
                      ("whole", lambda: whole(a.whole_cases.split(","), json.loads(a.whole)))):
        if name in parts:
            out[name] = job()
    Path(a.out + ".txt").write_text("\n".join(lines) + "\n")
    Path(a.out + ".json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
