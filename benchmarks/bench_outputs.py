"""Outputs on demand and honest run times (issue 23): a user's whole ``ltd simulate`` run.

* (a) ``studies/consists/freight_30.toml``: 2 HXD1 + 28 C80 over its 24 km route with a
  driving schedule (traction, coasting, dynamic brake, a service stop), 1,100 s on the
  default 0.05 s grid (22,001 output times), ``--csv`` with the default columns; with
  the figures (the default) and with ``--no-plots``; and the same command on the code
  before outputs on demand (``--before DIR``, a checkout of it) for comparison;
* (b) ``studies/consists/shuohuang_1p1_drive.toml``: the 212-vehicle 1+1 train driven
  over its route (traction, dynamic brake, a service application and release), ``--csv``
  with the figures, over ``--b-t-end`` s (default the full 1,800 s);
* (d) when (b) ran a window only: the post-processing of (b) on the full 1,800 s grid
  (36,001 output times) in its own process, on the states of a 20 s run repeated over
  it, for the cost and memory of the outputs at the full length;
* (c) the selection of (a)'s summary (every name it reads) in CasADi's virtual machine
  against the same Function compiled as C: per chunk of output times, and the compile
  time;
* (e) with (a), in one process on (a)'s run: each lever of the post-processing against
  its alternative in the same run, as ratios: the summary's numpy program built against
  loaded from the disk cache (ltdmodel/solvers/outputs.py, ``cached_program``), its one
  selection by numpy (ltdmodel/solvers/vectorised.py) against the VM and in two processes
  against one (the same values, bit for bit), the CSV's numbers by pyarrow's writer
  against Python's ``repr`` (the same doubles read back) and in two processes against
  one (the same bytes), the figures by two processes against one, each figure's drawing
  and savefig, and ltd simulate's overlap (the CSV here while a forked child draws the
  figures) with the figures' child alone against with a child of its own.

Each run is its own process (``python -m ltdmodel.cli simulate``), so its peak memory is
its own (``os.wait4``'s ``ru_maxrss``) and the times are those of its JSON summary
(ltdmodel/solvers/timing.py).  Targets: (a) ``postprocess_time_s <= integration_time_s +
1 s`` and peak memory <= 300 MB; (b) ``total_time_s <= 3 x integration_time_s`` and peak
memory <= 1.5 GB.  The machine is a shared 2-core one: the load average is printed with
each run; compare within one run.

    PYTHONPATH=. python benchmarks/bench_outputs.py [--before /work/main] [--b-t-end 1800] \\
        [--out benchmarks/results/bench_outputs.txt]

``--only a --out benchmarks/results/bench_outputs_a.txt`` is the run of docs/architecture.md's
"Measured again"; ``--write-docs`` writes that block from its JSON (:func:`render_a`).
"""

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
A = ROOT / "studies" / "consists" / "freight_30.toml"
B = ROOT / "studies" / "consists" / "shuohuang_1p1_drive.toml"
KEYS = ("build_time_s", "integration_time_s", "postprocess_time_s", "total_time_s",
        "peak_memory_MB")
LINES = []
RESULTS = {}


def say(text=""):
    print(text, flush=True)
    LINES.append(text)


def load():
    return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def simulate(cwd, consist, t_end, tmp, *, plots=True):
    """One ``ltd simulate CONSIST --t-end T --csv --json`` in its own process (the code of
    the checkout ``cwd``): (its JSON summary, process wall time s, its peak memory MB,
    the CSV's size MB)."""
    csv = Path(tmp) / "run.csv"
    cmd = [sys.executable, "-m", "ltdmodel.cli", "simulate", str(consist), "--t-end",
           str(t_end), "--csv", str(csv), "--json"]
    cmd += ["--out", str(Path(tmp) / "figures")] if plots else ["--no-plots"]
    env = dict(os.environ, PYTHONPATH=str(cwd))
    t0 = time.perf_counter()
    with open(Path(tmp) / "out.json", "w") as out, open(Path(tmp) / "err.txt", "w") as err:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: "
                           + (Path(tmp) / "err.txt").read_text()[-2000:])
    summary = json.loads((Path(tmp) / "out.json").read_text())
    return summary, wall, usage.ru_maxrss / 1024, csv.stat().st_size / 2**20


def report(label, summary, wall, peak, csv_mb):
    say(f"{label} ({load()})")
    say(f"  {summary['n_vehicles']} vehicles, {summary['t_end_s']:g} s, "
        f"{round(summary['t_end_s'] / summary['dt_s']) + 1} output times, "
        f"{summary['solver_steps']} IDAS steps, CSV {csv_mb:.0f} MB")
    times = {k: summary.get(k) for k in KEYS}
    if times["integration_time_s"] is None:  # the code before: no run times of its own
        times["integration_time_s"] = summary["wall_time_s"]
        times["build_time_s"] = summary.get("compile_time_s")
    say("  " + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} -"
                         for k, v in times.items()))
    say(f"  process: wall {wall:.2f} s, peak memory (ru_maxrss) {peak:.0f} MB")
    return {**times, "process_wall_s": wall, "process_peak_MB": peak, "csv_MB": csv_mb,
            "solver_steps": summary["solver_steps"], "t_end_s": summary["t_end_s"],
            "load": os.getloadavg()}


def compiled_selection(tmp):
    """(c) The 30-vehicle summary's selection in the virtual machine against the same
    Function generated as C and compiled (gcc -O1): instructions, seconds per chunk of
    OUTPUT_CHUNK times (each path called 5 times on one chunk of the run's own states),
    the compile time; and the old full evaluation's instruction count."""
    import casadi as ca
    import numpy as np
    from ltdmodel.components.train.energy import energy_output_names
    from ltdmodel.components.train.run import consist_train

    from ltdmodel.config import OUTPUT_CHUNK

    train = consist_train(A)
    res = train.simulate(100.0, dt=0.05)
    m = res.model
    names = (["s_head"] + [f"veh{k}.v" for k in range(1, train.n_vehicles + 1)]
             + train.coupling_force_names() + energy_output_names())
    f = m.selection_function(names)
    F = f.map("selection_chunk", "serial", OUTPUT_CHUNK, [2], [])
    t0 = time.perf_counter()
    cg = ca.CodeGenerator("selection.c", {"with_header": False})
    cg.add(F)
    src = cg.generate(str(tmp) + os.sep)
    lib = str(Path(tmp) / "selection.so")
    subprocess.run(["gcc", "-O1", "-fPIC", "-shared", src, "-o", lib, "-lm"], check=True)
    compile_s = time.perf_counter() - t0
    C = ca.external("selection_chunk", lib)
    k = OUTPUT_CHUNK
    args = (res.x[:, :k], res.z[:, :k], res.p, res.t[None, :k])
    per = {}
    for label, fn in (("VM", F), ("C", C)):
        t0 = time.perf_counter()
        for _ in range(5):
            y = np.asarray(fn(*args))
        per[label] = (time.perf_counter() - t0) / 5
        per[label + "_values"] = y
    diff = float(np.max(np.abs(per["VM_values"] - per["C_values"])))
    out = {"instructions": f.n_instructions(),
           "instructions_forces": m.selection_function(train.coupling_force_names())
           .n_instructions(),
           "instructions_all": m.observable_function().n_instructions(),
           "vm_chunk_s": per["VM"], "c_chunk_s": per["C"], "compile_s": compile_s,
           "max_difference": diff, "chunk": k, "load": os.getloadavg()}
    say(f"(c) the 30-vehicle summary's selection ({len(names)} names), {load()}")
    say(f"  instructions: {out['instructions']:,} (the 29 coupler forces alone "
        f"{out['instructions_forces']:,}; every observable {out['instructions_all']:,})")
    say(f"  one chunk of {k} times: VM {per['VM']:.3f} s, compiled C {per['C']:.3f} s "
        f"({per['VM'] / per['C']:.1f}x), largest difference {diff:.3g}; gcc -O1 "
        f"{compile_s:.2f} s")
    return out


def tiled(t_end, window, folder):
    """(d), in its own process: the post-processing of ``ltd simulate --csv`` (summary,
    CSV of the default columns, figures, summary JSON) of the (b) train on a full-length
    grid (``t_end`` s at 0.05 s) without its integration: the states of a ``window`` s run
    repeated over the grid (a trajectory of the right size, not a physical one: the
    figures and warnings show the repeats).  Prints one JSON line of its times."""
    import numpy as np
    from ltdmodel.components.train.run import consist_train, lean_names, plots, summarise

    from ltdmodel.solvers.result import Result

    train = consist_train(B)
    res = train.simulate(window, dt=0.05)
    n = int(round(t_end / 0.05)) + 1
    reps = -(-n // res.t.size)
    X = np.asfortranarray(np.tile(res.x, reps)[:, :n])
    Z = np.asfortranarray(np.tile(res.z, reps)[:, :n])
    del res.x, res.z
    long = Result(res.model, np.linspace(0.0, t_end, n), X, Z, res.p, stats=res.stats,
                  wall_time=res.wall_time, build_time=res.build_time, options=res.options)
    t0 = time.perf_counter()
    summary = summarise(train, long)
    t1 = time.perf_counter()
    long.to_csv(Path(folder) / "run.csv", lean_names(train))
    t2 = time.perf_counter()
    plots(train, long, summary, Path(folder) / "figures")
    (Path(folder) / "summary.json").write_text(json.dumps(summary, default=str))
    t3 = time.perf_counter()
    print(json.dumps({"output_times": n, "summary_s": t1 - t0, "csv_s": t2 - t1,
                      "figures_s": t3 - t2, "postprocess_s": t3 - t0,
                      "csv_MB": (Path(folder) / "run.csv").stat().st_size / 2**20}))


def run_tiled(t_end, window, tmp):
    """:func:`tiled` in its own process: (its times, its peak memory MB)."""
    cmd = [sys.executable, __file__, "--tiled", str(t_end), str(window), str(tmp)]
    with open(Path(tmp) / "tiled.json", "w") as out, open(Path(tmp) / "tiled.err", "w") as err:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                                stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError("tiled run failed: " + (Path(tmp) / "tiled.err").read_text()[-2000:])
    lines = (Path(tmp) / "tiled.json").read_text().strip().splitlines()
    out = json.loads(lines[-1])
    out["peak_MB"] = usage.ru_maxrss / 1024
    out["load"] = os.getloadavg()
    say(f"(d) the (b) train's post-processing on the full {t_end:g} s grid "
        f"({out['output_times']:,} output times; the states of a {window:g} s run repeated), "
        f"{load()}")
    say(f"  summary {out['summary_s']:.2f} s, CSV {out['csv_s']:.2f} s ({out['csv_MB']:.0f} "
        f"MB), figures and summary.json {out['figures_s']:.2f} s: post-processing "
        f"{out['postprocess_s']:.2f} s; peak memory (ru_maxrss) {out['peak_MB']:.0f} MB")
    return out


def timed(fn, *args, **kw):
    """(seconds, result) of ``fn(*args, **kw)``."""
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return time.perf_counter() - t0, out


def phases(tmp):
    """(e) The post-processing of (a)'s run lever by lever, in this process (see the
    module docstring): seconds of each path, the load, and the checks that the paths give
    the same values and files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from ltdmodel.components.train import run as runner
    from ltdmodel.components.train.energy import energy_output_names
    from ltdmodel.components.train.lateral import lateral_peaks

    from ltdmodel.solvers import outputs
    from ltdmodel.solvers.forked import in_forks
    from ltdmodel.solvers.outputs import Selection, program

    train = runner.consist_train(A)
    res = train.simulate(1100.0, dt=0.05)
    # the names of the summary's one chunked pass (components.train.run.summarise: the
    # states it reads are rows of the trajectory, the pipes' drop times a pass of their own)
    names = list(dict.fromkeys(
        train.coupling_force_names() + energy_output_names()
        + [m for ms, _ in lateral_peaks(train).values() for m in ms]))
    out = {"integration_s": res.wall_time, "names": len(names), "load": os.getloadavg()}
    # the program built (as the first run of a model) and loaded from the disk cache (as
    # the next); each evaluation in one process (workers=1), the program new to it
    fresh = {}
    outputs.cached_program(res.model.selection_function(Selection(res.model, names)
                                                        .expressions))  # on disk
    for label, cache in (("built", "0"), ("loaded", "1")):
        os.environ["LTDMODEL_PROGRAM_CACHE"] = cache
        outputs._PROGRAMS.clear()
        sel = Selection(res.model, names)
        fresh[label] = timed(sel.evaluate, res, workers=1)
    os.environ.pop("LTDMODEL_PROGRAM_CACHE")
    out["summary_built_s"], out["summary_loaded_s"] = (fresh[k][0] for k in ("built", "loaded"))
    fast = Selection(res.model, names)
    out["summary_numpy_s"], Y = timed(fast.evaluate, res, workers=1)
    slow = Selection(res.model, names, backend="VM")
    out["summary_vm_s"], R = timed(slow.evaluate, res, workers=1)
    out["identical_values"] = bool(np.array_equal(Y, R, equal_nan=True)
                                   and np.array_equal(fresh["built"][1], Y, equal_nan=True)
                                   and np.array_equal(fresh["loaded"][1], Y, equal_nan=True))
    out["summary_2_s"], Y2 = timed(Selection(res.model, names).evaluate, res, workers=2)
    out["identical_values"] &= bool(np.array_equal(Y2, Y, equal_nan=True))
    prog = program(res.model, fast.expressions)
    out.update({"backend": fast.backend, "chunk": fast.chunk, "chunks": fast.calls,
                "instructions": res.model.selection_function(fast.expressions)
                .n_instructions(), "instructions_merged": len(prog.steps)})
    say(f"(e) (a)'s post-processing lever by lever, in one process ({load()})")
    say(f"  integration {res.wall_time:.2f} s; the summary's {len(names)} names, in one "
        f"process: its program built and evaluated {out['summary_built_s']:.2f} s, loaded "
        f"from the disk cache and evaluated {out['summary_loaded_s']:.2f} s "
        f"({out['summary_built_s'] / out['summary_loaded_s']:.2f}x); evaluated (the program "
        f"at hand) by numpy {out['summary_numpy_s']:.2f} s ({fast.calls} chunks of "
        f"{fast.chunk} times, {out['instructions_merged']:,} instructions of "
        f"{out['instructions']:,} after merging repeats) against the VM "
        f"{out['summary_vm_s']:.2f} s ({out['summary_vm_s'] / out['summary_numpy_s']:.1f}x), "
        f"by numpy in two processes {out['summary_2_s']:.2f} s; identical: "
        f"{out['identical_values']}")
    summary = runner.summarise(train, res)
    lean = runner.lean_names(train)
    files = {}
    for label, writer, workers in (("python_1", "python", 1), ("arrow_1", "arrow", 1),
                                   ("arrow_2", "arrow", 2)):
        path = Path(tmp) / f"phase_{label}.csv"
        out[f"csv_{label}_s"], _ = timed(res.to_csv, path, lean, workers=workers,
                                         writer=writer)
        files[label] = path.read_bytes()
    out["csv_identical"] = files["arrow_1"] == files["arrow_2"]
    out["csv_same_doubles"] = same_doubles(files["python_1"], files["arrow_1"])
    say(f"  CSV ({len(lean)} columns): one process, Python's repr {out['csv_python_1_s']:.2f} "
        f"s, pyarrow's writer {out['csv_arrow_1_s']:.2f} s "
        f"({out['csv_python_1_s'] / out['csv_arrow_1_s']:.2f}x), the same doubles: "
        f"{out['csv_same_doubles']}; pyarrow in two processes {out['csv_arrow_2_s']:.2f} s, "
        f"the same bytes: {out['csv_identical']}")
    for workers in (1, 2):
        out[f"figures_{workers}_s"], _ = timed(runner.plots, train, res, dict(summary),
                                               Path(tmp) / f"figs{workers}", workers=workers)
    # ltd simulate's overlap: the CSV here while a forked child draws the figures, alone
    # or with a child of its own (the CSV takes this process a fraction of their time)
    runner.figures_ready()
    for workers in (1, 2):
        out[f"overlap_{workers}_s"], _ = timed(in_forks, [
            functools.partial(res.to_csv, Path(tmp) / "overlap.csv", lean, workers=1),
            functools.partial(runner.plots, train, res, dict(summary),
                              Path(tmp) / f"overlap{workers}", workers=workers)], 2)
    say(f"  the CSV here while a child draws the figures: alone {out['overlap_1_s']:.2f} s, "
        f"with a child of its own {out['overlap_2_s']:.2f} s "
        f"({out['overlap_1_s'] / out['overlap_2_s']:.2f}x)")
    per = {}
    for name, draw in runner._figures(train, res, summary):
        t_draw, fig = timed(draw, plt)
        t_tight, _ = timed(fig.savefig, Path(tmp) / name, dpi=runner.FIGURE_DPI,
                           bbox_inches="tight")
        plt.close(fig)
        fig = draw(plt)
        t_once, ok = timed(runner.save_tight, fig, Path(tmp) / f"once_{name}")
        plt.close(fig)
        per[name] = {"draw_s": t_draw, "savefig_tight_s": t_tight, "save_tight_s": t_once,
                     "one_draw": ok}
    out["figures"] = per
    tight = sum(v["savefig_tight_s"] for v in per.values())
    once = sum(v["save_tight_s"] for v in per.values())
    say(f"  figures: one process {out['figures_1_s']:.2f} s, two "
        f"{out['figures_2_s']:.2f} s ({out['figures_1_s'] / out['figures_2_s']:.2f}x); "
        "each (making its artists + savefig tight, two draws / save_tight, one draw): "
        + ", ".join(f"{k} {v['draw_s']:.2f} + {v['savefig_tight_s']:.2f} / "
                    f"{v['save_tight_s']:.2f} s" for k, v in per.items())
        + f"; the five saved {tight:.2f} s against {once:.2f} s ({tight / once:.2f}x)")
    say(f"  (load after: {load()})")
    return out


def same_doubles(a, b):
    """Whether the CSV texts ``a`` and ``b`` (bytes) have the same header and read back to
    the same doubles, bit for bit (the zeros' signs, NaN for NaN)."""
    import numpy as np

    def doubles(text):
        head, _, body = text.partition(b"\r\n")
        values = np.array([float(v) for v in body.replace(b"\r\n", b",").split(b",")[:-1]])
        return head, values

    (ha, va), (hb, vb) = doubles(a), doubles(b)
    return bool(ha == hb and va.shape == vb.shape and np.array_equal(va, vb, equal_nan=True)
                and np.array_equal(np.signbit(va), np.signbit(vb)))


DOC = ROOT / "docs" / "architecture.md"
BEGIN_A, END_A = "<!-- bench_outputs_a:begin -->", "<!-- bench_outputs_a:end -->"
RESULTS_A = ROOT / "benchmarks" / "results" / "bench_outputs_a.json"


def render_a(r):
    """The markdown block of docs/architecture.md ("Measured again") from the results of
    ``--only a`` (bench_outputs_a.json)."""
    a, b, e = r["a"], r["a_no_plots"], r["e"]
    loads = [x["load"][0] for x in (a, b, e)]
    rows = []
    for label, x in (("`ltd simulate ... --csv`, figures", a), ("the same, `--no-plots`", b)):
        ok = x["postprocess_time_s"] <= x["integration_time_s"] + 1.0
        margin = x["postprocess_time_s"] <= x["integration_time_s"] + MARGIN
        rows.append(f"| {label} | {x['integration_time_s']:.2f} | "
                    f"{x['postprocess_time_s']:.2f} | "
                    f"{x['postprocess_time_s'] / x['integration_time_s']:.1f} | "
                    f"{'met' if ok else 'not met'} | {'met' if margin else 'not met'} | "
                    f"{x['peak_memory_MB']:.0f} |")
    tight = sum(v["savefig_tight_s"] for v in e["figures"].values())
    once = sum(v["save_tight_s"] for v in e["figures"].values())
    return "\n".join([
        "### Measured again (the regression; benchmarks/results/bench_outputs_a.{txt,json})",
        "",
        "One run of `bench_outputs.py --only a --out benchmarks/results/bench_outputs_a.txt` "
        f"(generated: `--write-docs`), the shared 2-core machine at a load average of "
        f"{min(loads):.1f}-{max(loads):.1f}, case (a) in processes of their own, then (e) "
        "each lever against its alternative in one process on (a)'s run:",
        "",
        "| run (a), 22,001 output times | integration (s) | post-processing (s) | ratio | "
        f"target (<= integration + 1 s) | margin (<= integration + {MARGIN:g} s) | "
        "peak memory (MB) |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"* **the summary's one pass** ({e['names']} names, {e['chunks']} chunks of "
        f"{e['chunk']:,} times, {e['instructions_merged']:,} instructions of "
        f"{e['instructions']:,} after merging repeats), in one process: its numpy program "
        f"built and evaluated {e['summary_built_s']:.2f} s, loaded from the disk cache and "
        f"evaluated {e['summary_loaded_s']:.2f} s; evaluated by numpy "
        f"{e['summary_numpy_s']:.2f} s against the VM's {e['summary_vm_s']:.2f} s "
        f"({e['summary_vm_s'] / e['summary_numpy_s']:.1f}x), by numpy in two processes "
        f"{e['summary_2_s']:.2f} s; the same values: "
        f"{'yes' if e['identical_values'] else 'NO'}; the integration in that process "
        f"{e['integration_s']:.2f} s;",
        f"* **the CSV**: one process, Python's `repr` {e['csv_python_1_s']:.2f} s, pyarrow's "
        f"writer {e['csv_arrow_1_s']:.2f} s "
        f"({e['csv_python_1_s'] / e['csv_arrow_1_s']:.1f}x; the same doubles: "
        f"{'yes' if e['csv_same_doubles'] else 'NO'}), pyarrow's in two processes "
        f"{e['csv_arrow_2_s']:.2f} s (the same bytes: {'yes' if e['csv_identical'] else 'NO'});",
        f"* **the figures**: one process {e['figures_1_s']:.2f} s, two "
        f"{e['figures_2_s']:.2f} s; the five saved from one draw (`save_tight`) "
        f"{once:.2f} s against `savefig(bbox_inches=\"tight\")`'s {tight:.2f} s "
        f"({tight / once:.2f}x); the CSV here while a forked child draws the figures: "
        f"alone {e['overlap_1_s']:.2f} s, with a child of its own {e['overlap_2_s']:.2f} s "
        f"({e['overlap_1_s'] / e['overlap_2_s']:.2f}x).",
    ])


def write_docs(results):
    """Replace the block between BEGIN_A and END_A in docs/architecture.md."""
    text = DOC.read_text()
    head, rest = text.split(BEGIN_A)
    _, tail = rest.split(END_A)
    DOC.write_text(head + BEGIN_A + "\n" + render_a(results) + "\n" + END_A + tail)


#: s: the margin asked of (a) with figures on a quiet machine (issue 23: dependable)
MARGIN = 0.6


def target(label, ok, text):
    say(f"  target {label}: {text}: {'met' if ok else 'NOT met'}")
    return bool(ok)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="a checkout of the code before outputs on demand")
    ap.add_argument("--b-t-end", type=float, default=1800.0)
    ap.add_argument("--out", default="benchmarks/results/bench_outputs.txt")
    ap.add_argument("--only", nargs="+", choices=("a", "b", "c"), default=("a", "b", "c"),
                    help="the runs to make (default all; (d) goes with (b))")
    ap.add_argument("--tiled", nargs=3, metavar=("T_END", "WINDOW", "DIR"),
                    help="(internal) run (d) in this process")
    ap.add_argument("--write-docs", action="store_true",
                    help="write docs/architecture.md's 'Measured again' from "
                         "bench_outputs_a.json, run nothing")
    args = ap.parse_args()
    if args.write_docs:
        return write_docs(json.loads(RESULTS_A.read_text()))
    if args.tiled:
        return tiled(float(args.tiled[0]), float(args.tiled[1]), args.tiled[2])
    say(f"bench_outputs: {os.cpu_count()} CPUs, {load()}, python {sys.version.split()[0]}")
    say()
    with tempfile.TemporaryDirectory() as tmp:
        if "a" in args.only:
            run_a(args, tmp)
        if "c" in args.only:
            say()
            RESULTS["c"] = compiled_selection(tmp)
        if "b" in args.only:
            say()
            run_b(args, tmp)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(LINES) + "\n")
    out.with_suffix(".json").write_text(json.dumps(RESULTS, indent=1) + "\n")
    print(f"wrote {out} and {out.with_suffix('.json')}")


def run_a(args, tmp):
    """(a) with and without the figures, and before outputs on demand (``--before``)."""
    simulate(ROOT, A, 1100.0, tmp, plots=False)  # warm the compiled-code cache
    r = RESULTS["a"] = report("(a) freight_30, 1,100 s, --csv, figures",
                              *simulate(ROOT, A, 1100.0, tmp))
    target("(a) time", r["postprocess_time_s"] <= r["integration_time_s"] + 1.0,
           f"postprocess {r['postprocess_time_s']:.2f} s <= integration "
           f"{r['integration_time_s']:.2f} s + 1 s")
    target("(a) time with the margin",
           r["postprocess_time_s"] <= r["integration_time_s"] + MARGIN,
           f"postprocess {r['postprocess_time_s']:.2f} s <= integration "
           f"{r['integration_time_s']:.2f} s + {MARGIN:g} s")
    target("(a) memory", r["peak_memory_MB"] <= 300.0,
           f"peak {r['peak_memory_MB']:.0f} MB <= 300 MB")
    r = RESULTS["a_no_plots"] = report("(a) the same, --no-plots",
                                       *simulate(ROOT, A, 1100.0, tmp, plots=False))
    target("(a) time without figures",
           r["postprocess_time_s"] <= r["integration_time_s"] + 1.0,
           f"postprocess {r['postprocess_time_s']:.2f} s <= integration "
           f"{r['integration_time_s']:.2f} s + 1 s")
    say()
    RESULTS["e"] = phases(tmp)
    if args.before:
        RESULTS["a_before"] = report(f"(a) before (the code of {args.before}), "
                                     "--no-plots",
                                     *simulate(Path(args.before), A, 1100.0, tmp,
                                               plots=False))


def run_b(args, tmp):
    """(b) the 212-vehicle drive and, over a window, (d)."""
    simulate(ROOT, B, 1.0, tmp, plots=False)  # warm the compiled-code cache
    window = "" if args.b_t_end == 1800.0 else " (a window of the 1,800 s run)"
    r = RESULTS["b"] = report(f"(b) shuohuang_1p1_drive, {args.b_t_end:g} s{window}, "
                              "--csv, figures", *simulate(ROOT, B, args.b_t_end, tmp))
    target("(b) time", r["total_time_s"] <= 3 * r["integration_time_s"],
           f"total {r['total_time_s']:.2f} s <= 3 x integration "
           f"{r['integration_time_s']:.2f} s")
    target("(b) memory", r["peak_memory_MB"] <= 1500.0,
           f"peak {r['peak_memory_MB']:.0f} MB <= 1,500 MB")
    if args.b_t_end < 1800.0:
        say()
        RESULTS["d"] = run_tiled(1800.0, 20.0, tmp)


if __name__ == "__main__":
    main()
