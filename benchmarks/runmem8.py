"""The peak memory of a long ``ltd simulate`` run (issues 22/23), before and after the
integrator is freed when its run ends (``simulate(keep_integrator=False)``, run_consist).

(a) ``ltd simulate CONSIST --t-end T --brake B --csv FILE --json`` (default CSV columns),
``--no-plots`` and with the figures, on the base commit (``--base``, git archive) and on
this tree, alternately in fresh processes: each run through benchmarks/runmem8_phases.py
(the resident memory phase by phase from /proc/self/status, the sha256 of the
trajectory: the same run bit for bit) and once plainly (the summary's own
``peak_memory_MB``, ``ru_maxrss``); the summary's times, the load.  Cases: freight_30
(1,100 s) with both brakes and the 30-minute route (shuohuang_1p1_drive, 1,800 s)
calibrated; ``--pneumatic-30min`` adds it with the pneumatic brake (~5 min a run, through
the phases only), ``--figures-30min`` runs only the 30-minute route calibrated with the
figures (their results are files of their own, ``--out``; ``--write-docs`` reads them).

(b) ``--segments``, measured, not adopted: the alternative that bounds CasADi's output
pattern, IDAS restarted every ``M`` output intervals (one integrator per segment, built at
its start: a restart at order 1 and the first step, the trajectory moved at the
tolerance's level), against the single integration, each in a fresh process of this tree:
the integration's peak memory, wall and CPU time (segments' construction included and
apart), IDAS steps, the distance and the largest forces; beside them the single
integration with its first step one ulp smaller (M -1): how far the path moves anyway.

Usage: PYTHONPATH=. python benchmarks/runmem8.py --segments (writes
benchmarks/results/runmem8.{json,txt}); ... --pneumatic-30min --cases "shuohuang_1p1_drive
pneumatic" --out benchmarks/results/runmem8_pneumatic_30min; ... --figures-30min --out
benchmarks/results/runmem8_figures_30min; --write-docs.  Measurement only.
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

ROOT = Path(__file__).parents[1]
OUT = ROOT / "benchmarks" / "results" / "runmem8"
PHASES = ROOT / "benchmarks" / "runmem8_phases.py"
#: name -> (consist, t_end s, brake, modes)
CASES = {
    "freight_30 calibrated": ("freight_30", 1100.0, "calibrated", ("no-plots", "figures")),
    "freight_30 pneumatic": ("freight_30", 1100.0, "pneumatic", ("no-plots", "figures")),
    "shuohuang_1p1_drive calibrated": ("shuohuang_1p1_drive", 1800.0, "calibrated",
                                       ("no-plots",)),
}
FIGURES_30MIN = {"shuohuang_1p1_drive calibrated": ("shuohuang_1p1_drive", 1800.0,
                                                    "calibrated", ("figures",))}
PNEUMATIC_30MIN = {"shuohuang_1p1_drive pneumatic": ("shuohuang_1p1_drive", 1800.0,
                                                     "pneumatic", ("no-plots",))}
#: the summary's keys recorded
KEYS = ("build_time_s", "integration_time_s", "postprocess_time_s", "total_time_s",
        "peak_memory_MB", "distance_m", "max_draft_kN", "max_buff_kN", "solver_steps")
#: output intervals per segment of (b)
SEGMENTS = (2000, 6000)
SEGMENT_CASES = ("freight_30 pneumatic", "shuohuang_1p1_drive calibrated")


def simulate_args(case, mode, tmp):
    consist, t_end, brake, _ = {**CASES, **PNEUMATIC_30MIN}[case]
    args = [str(ROOT / "studies" / "consists" / f"{consist}.toml"), "--t-end", f"{t_end:g}",
            "--brake", brake, "--csv", str(Path(tmp) / "run.csv"), "--json"]
    return args + (["--no-plots"] if mode == "no-plots" else ["--out", str(Path(tmp) / "fig")])


def child(cmd, tree):
    """Run ``cmd`` in ``tree`` (PYTHONPATH, cwd): (stdout, wall s, CPU s of the child,
    load before)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    load = os.getloadavg()[0]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - w
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {done.stderr.strip()[-2000:]}")
    cpu = r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime
    return done.stdout, round(wall, 3), round(cpu, 3), round(load, 2)


def one_command(case, mode, tree, tmp, plain=True):
    """One case on ``tree``: the phases' run and (``plain``) the plain run."""
    args = simulate_args(case, mode, tmp)
    out, wall, cpu, load = child([sys.executable, str(PHASES), *args], tree)
    phases = json.loads(out.strip().splitlines()[-1])
    summary = phases.pop("summary")
    row = {"phases": phases, "phases_summary": {k: summary.get(k) for k in KEYS},
           "phases_wall_s": wall, "phases_cpu_s": cpu, "phases_load": load}
    if not plain:
        return row
    out, wall, cpu, load = child([sys.executable, "-m", "ltdmodel.cli", "simulate", *args],
                                 tree)
    summary = json.loads(out[out.index("{"):])
    row.update({"summary": {k: summary.get(k) for k in KEYS}, "wall_s": wall, "cpu_s": cpu,
                "load": load})
    return row


# -- (b): segments ---------------------------------------------------------------------------

def segment_child(case, m):
    """In this process: ``case``'s run as one integration (``m`` 0) or in segments of
    ``m`` output intervals; its costs, peak memory and summary."""
    import numpy as np
    from ltdmodel.components.train import run as run_mod
    from ltdmodel.components.train.spec import TOLERANCES

    import ltdmodel as ltd
    from ltdmodel.solvers.result import Result
    from ltdmodel.solvers.simulate import _with_first_step, dae_for, solver_options
    from ltdmodel.solvers.timing import peak_memory_MB

    consist, t_end, brake, _ = CASES[case]
    train = run_mod.consist_train(ROOT / "studies" / "consists" / f"{consist}.toml",
                                  brake=brake)
    model = ltd.compile(train)
    t = np.linspace(0.0, t_end, int(round(t_end / 0.05)) + 1)
    base = peak_memory_MB()
    w, c = time.perf_counter(), time.process_time()
    build = 0.0
    if m <= 0:  # one integration; -1: its first step one ulp smaller (the path's scatter)
        opts = dict(TOLERANCES)
        if m < 0:
            step0 = _with_first_step({}, t)["step0"]
            opts["step0"] = float(np.nextafter(step0, 0.0))
        res = ltd.simulate(model, t, progress=False, keep_integrator=False, **opts)
        build, steps = res.build_time, res.stats["nsteps"]
    else:
        import casadi as ca

        opts = solver_options(model, _with_first_step(TOLERANCES, t))  # the whole run's step0
        dae, nom = dae_for(model), model.state_nominal
        p = model.parameter_vector(None)
        X, Z = (np.zeros((k, t.size), order="F") for k in (model.nx, model.nz))
        x0, z0 = model.state_vector(None) / nom, model.alg_start.copy()
        steps = 0
        for a in range(0, t.size - 1, m):
            b = min(a + m, t.size - 1)
            tb = time.perf_counter()
            F = ca.integrator(f"{model.name}_seg", "idas", dae, float(t[a]),
                              [float(v) for v in t[a:b + 1]], opts)
            build += time.perf_counter() - tb
            buf, ev = F.buffer()  # IDAS writes into the trajectory's columns a..b
            keep = [np.ascontiguousarray(v, float) for v in (x0, z0, p)]
            for name, v in zip(("x0", "z0", "p"), keep):
                if v.size:
                    buf.set_arg(F.index_in(name), memoryview(v))
            for name, A in (("xf", X), ("zf", Z)):
                if A.shape[0]:
                    buf.set_res(F.index_out(name), memoryview(A[:, a:b + 1].ravel(order="F")))
            ev()
            if buf.ret() != 0:
                raise RuntimeError(f"segment {t[a]:g}-{t[b]:g} s failed")
            steps += int(buf.stats()["nsteps"])
            x0, z0 = X[:, b].copy(), Z[:, b].copy()
            del F, buf, ev
        X *= nom[:, None]
        res = Result(model, t, X, Z, p, stats={"nsteps": steps}, wall_time=0.0,
                     build_time=build, options=opts)
    wall, cpu = time.perf_counter() - w, time.process_time() - c
    peak = peak_memory_MB()
    summary = run_mod.summarise(train, res)
    return {"case": case, "segment_intervals": m, "nx": model.nx, "nz": model.nz,
            "n_times": int(t.size), "base_MB": round(base, 1), "run_peak_MB": round(peak, 1),
            "wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "build_s": round(build, 3),
            "solver_steps": steps, "load": round(os.getloadavg()[0], 2),
            "distance_m": summary["distance_m"], "max_draft_kN": summary["max_draft_kN"],
            "max_buff_kN": summary["max_buff_kN"],
            "final_speed_kmh": summary["final_speed_kmh"],
            "envelope_draft_kN": summary["envelope_draft_kN"],
            "envelope_buff_kN": summary["envelope_buff_kN"]}


def segment_rows():
    rows = []
    for case in SEGMENT_CASES:
        ref = None
        for m in (0, -1, *SEGMENTS):
            out, wall, cpu, load = child([sys.executable, __file__, "--segment-child", case,
                                          str(m)], ROOT)
            r = json.loads(out.strip().splitlines()[-1])
            if m == 0:
                ref = r
            r["d_distance_m"] = r["distance_m"] - ref["distance_m"]
            r["d_max_draft_kN"] = r["max_draft_kN"] - ref["max_draft_kN"]
            r["d_max_buff_kN"] = r["max_buff_kN"] - ref["max_buff_kN"]
            r["max_d_envelope_kN"] = max(
                abs(a - b) for k in ("envelope_draft_kN", "envelope_buff_kN")
                for a, b in zip(r[k], ref[k]))
            rows.append({k: v for k, v in r.items() if not k.startswith("envelope")})
            print(json.dumps(rows[-1]), flush=True)
    return rows


def report(results):
    lines = [f"runmem8: ltd simulate's peak memory, {results['base']} (before) against "
             f"{results['head']} (after), fresh processes, 2 shared cores "
             f"({results['date']})", "",
             f"{'case':32s} {'mode':9s} {'tree':6s} {'peak MB':>8s} {'ru_maxrss':>9s} "
             f"{'build':>6s} {'integ':>6s} {'post':>6s} {'total':>6s} {'load':>5s} same"]
    for r in results["commands"]:
        for tree in ("before", "after"):
            x = r[tree]
            s = x.get("summary", {**x["phases_summary"], "peak_memory_MB": float("nan")})
            same = (x["phases"]["trajectory_sha256"]
                    == r["before"]["phases"]["trajectory_sha256"])
            lines.append(f"{r['case']:32s} {r['mode']:9s} {tree:6s} "
                         f"{x['phases']['peak_MB']:8.1f} {s['peak_memory_MB']:9.1f} "
                         f"{s['build_time_s']:6.2f} {s['integration_time_s']:6.2f} "
                         f"{s['postprocess_time_s']:6.2f} {s['total_time_s']:6.2f} "
                         f"{x.get('load', x['phases_load']):5.2f} "
                         f"{'yes' if same else 'NO'}")
    lines += ["", "phases (after; peak / resident at the end, MB):"]
    for r in results["commands"]:
        segs = r["after"]["phases"]["segments"]
        lines.append(f"  {r['case']} {r['mode']}: " + "; ".join(
            f"{label} {peak:.0f}/{rss:.0f}" for label, peak, rss in segs
            if " / after " not in label))
    if results.get("segments"):
        lines += ["", "(b) IDAS restarted every M output intervals (M 0: one integration), "
                  "this tree:",
                  f"{'case':32s} {'M':>5s} {'peak MB':>8s} {'wall':>7s} {'cpu':>7s} "
                  f"{'build':>6s} {'steps':>6s} {'d dist m':>9s} {'d draft':>8s} "
                  f"{'d buff':>8s} {'d env kN':>8s} {'load':>5s}"]
        for r in results["segments"]:
            lines.append(f"{r['case']:32s} {r['segment_intervals']:5d} {r['run_peak_MB']:8.1f} "
                         f"{r['wall_s']:7.2f} {r['cpu_s']:7.2f} {r['build_s']:6.2f} "
                         f"{r['solver_steps']:6d} {r['d_distance_m']:9.3f} "
                         f"{r['d_max_draft_kN']:8.3f} {r['d_max_buff_kN']:8.3f} "
                         f"{r['max_d_envelope_kN']:8.3f} {r['load']:5.2f}")
    return lines


DOC = ROOT / "docs" / "architecture.md"
BEGIN = "<!-- runmem8:begin (generated: benchmarks/runmem8.py --write-docs) -->"
END = "<!-- runmem8:end -->"


def segment(r, label):
    """(peak MB, resident MB at its end) of the phase ``label`` of a phases' run."""
    return next((peak, rss) for name, peak, rss in r["phases"]["segments"] if name == label)


#: the results of the runs of their own (``--figures-30min``, ``--pneumatic-30min``)
EXTRAS = ("runmem8_figures_30min.json", "runmem8_pneumatic_30min.json")


def extras():
    """The committed results of EXTRAS that exist."""
    paths = [OUT.parent / name for name in EXTRAS]
    return [json.loads(p.read_text()) for p in paths if p.exists()]


def render(results, more=()):
    """docs/architecture.md's block: the table of (a) and the prose of its phases and of
    (b), from the results (and ``more``: those of the runs of their own, EXTRAS)."""
    rows = results["commands"] + [r for m in more for r in m["commands"]]
    lines = ["| `ltd simulate ... --csv --json` | peak before (MB) | after (MB) | "
             "build / integration / post-processing before (s) | after (s) | "
             "process CPU before / after (s) | trajectory bit for bit | load |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b, a = r["before"], r["after"]
        # the plain run's times where there is one (the 30-minute pneumatic: the phases')
        tb, ta = (x.get("summary", x["phases_summary"]) for x in (b, a))
        cb, ca = (x.get("cpu_s", x["phases_cpu_s"]) for x in (b, a))
        loads = [x.get("load", x["phases_load"]) for x in (b, a)]
        same = b["phases"]["trajectory_sha256"] == a["phases"]["trajectory_sha256"]
        lines.append(
            f"| {r['case']}, {'`--no-plots`' if r['mode'] == 'no-plots' else 'figures'} | "
            f"{b['phases']['peak_MB']:,.0f} | **{a['phases']['peak_MB']:,.0f}** | "
            f"{tb['build_time_s']:.1f} / {tb['integration_time_s']:.1f} / "
            f"{tb['postprocess_time_s']:.1f} | {ta['build_time_s']:.1f} / "
            f"{ta['integration_time_s']:.1f} / {ta['postprocess_time_s']:.1f} | "
            f"{cb:.1f} / {ca:.1f} | {'yes' if same else 'NO'} | "
            f"{min(loads):.1f}-{max(loads):.1f} |")
    by = {(r["case"], r["mode"]): r for r in rows}
    f30 = by[("freight_30 pneumatic", "no-plots")]
    b, a = f30["before"], f30["after"]
    pattern = segment(a, "integrator")[1] - segment(a, "cli / after compile")[1]
    traj = segment(a, "the run")[1] - segment(a, "run buffers")[1]
    text = [
        "", f"Phase by phase (`benchmarks/runmem8_phases.py`: the resident set and its peak "
        "from /proc/self/status at each phase's boundaries; freight_30 pneumatic, "
        "`--no-plots`, after): the imports leave "
        f"{segment(a, 'imports')[1]:.0f} MB (numpy, CasADi and, through the compiler, scipy), "
        f"the train build and the compile {segment(a, 'cli / after compile')[1]:.0f} MB; the "
        f"integrator's construction peaks at {segment(a, 'integrator')[0]:.0f} MB and keeps "
        f"{pattern:.0f} MB, its output pattern (8 bytes per value of the 499 states x 22,001 "
        f"times, built through a transient of twice that); the run fills the trajectory, "
        f"{traj:.0f} MB more: {segment(a, 'the run')[0]:.0f} MB, the peak. Before, the "
        "integrator stayed in the model's cache through the outputs, which started from "
        f"{segment(b, 'result')[1]:.0f} MB: the summary peaked at "
        f"{segment(b, 'summary')[0]:.0f} MB and the CSV at {segment(b, 'csv')[0]:.0f} MB. "
        "`run_consist` now runs `simulate(keep_integrator=False)` "
        "(`ltdmodel/solvers/simulate.py`): the integrator is freed when its run ends, before "
        f"the Result is made, and the outputs start from {segment(a, 'result')[1]:.0f} MB "
        f"(the summary's peak {segment(a, 'summary')[0]:.0f}, the CSV's "
        f"{segment(a, 'csv')[0]:.0f} MB). A sweep keeps it (the default, "
        "`keep_integrator=True`: built once for all its runs on one grid). A long run's peak "
        "is so its integration's: the trajectory and, beside it, CasADi's pattern as large, "
        "on top of the build. With the figures, matplotlib, imported during the run so "
        "that the import overlaps the integration, adds its ~30 MB to that peak (imported "
        "after the run, it would cost post-processing its import's time instead; not "
        "done)."]
    p30 = by.get(("shuohuang_1p1_drive pneumatic", "no-plots"))
    if p30:
        b30, a30 = p30["before"]["phases"]["peak_MB"], p30["after"]
        kept = segment(a30, "integrator")[1] - segment(a30, "cli / after compile")[1]
        text[-1] += (
            f" The 30-minute route with the pneumatic brake ({b30:,.0f} -> "
            f"{a30['phases']['peak_MB']:,.0f} MB) stays above its 1.5 GB target: its "
            f"integrator keeps {kept:,.0f} MB of pattern, and after the run its summary "
            f"alone peaks at {segment(a30, 'summary')[0]:,.0f} MB.")
    text[-1] += (" The times scatter with the machine's load (other sessions, and this "
                 "benchmark's two runs at once): the integration is the same computation "
                 "before and after, the same steps to the bit.")
    segs = results.get("segments") or []
    if segs:
        text += ["", "**What would remove the pattern, measured, not adopted** "
                 "(`benchmarks/runmem8.py --segments`, this tree): IDAS restarted every M "
                 "output intervals, an integrator built for each segment (a restart at "
                 "order 1 from the first step), against the one integration (M 0) and beside "
                 "it the one integration with its first step one ulp smaller (M -1, how far "
                 "the path moves anyway):", "",
                 "| run | M | peak of the run (MB) | wall / CPU (s) | of which built (s) | "
                 "IDAS steps | distance moved (m) | largest draft / buff moved (kN) | "
                 "largest move of a coupling's envelope (kN) | load |",
                 "|---|---|---|---|---|---|---|---|---|---|"]
        for r in segs:
            text.append(
                f"| {r['case']} | {r['segment_intervals']:,} | {r['run_peak_MB']:,.0f} | "
                f"{r['wall_s']:.1f} / {r['cpu_s']:.1f} | {r['build_s']:.1f} | "
                f"{r['solver_steps']:,} | {r['d_distance_m']:+.2f} | "
                f"{r['d_max_draft_kN']:+.2f} / {r['d_max_buff_kN']:+.2f} | "
                f"{r['max_d_envelope_kN']:.2f} | {r['load']:.1f} |")
        d = {(r["case"], r["segment_intervals"]): r for r in segs}
        m = min(SEGMENTS)
        parts = []
        for case in SEGMENT_CASES:
            one, ulp, seg = d[(case, 0)], d[(case, -1)], d[(case, m)]
            parts.append(
                f"{case}'s peak {one['run_peak_MB']:,.0f} -> {seg['run_peak_MB']:,.0f} MB "
                f"for {100 * (seg['cpu_s'] / one['cpu_s'] - 1):+.0f} % CPU time, its distance "
                f"moved by {seg['d_distance_m']:+.1f} m against {ulp['d_distance_m']:+.2f} m "
                "for one ulp of the first step")
        text += ["", f"Segments of {m:,} intervals take " + "; ".join(parts) + ". The "
                 "pattern goes (the peak is the trajectory and one segment's pattern over the "
                 "build), but the restarts move the trajectory: on the 30-minute calibrated "
                 "run about as far as the first step's ulp does, on freight_30 with the "
                 "pneumatic brake far beyond it. So one IDAS integration stays, as "
                 "ltdmodel.solvers.simulate promises: restarts would move the validated "
                 "results, and are not taken."]
    return "\n".join(lines + text)


def write_docs():
    from benchmarks.reporting import replace_block

    results = json.loads(OUT.with_suffix(".json").read_text())
    replace_block(DOC, BEGIN, END, render(results, extras()))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="d86f525")
    ap.add_argument("--cases", nargs="+", default=None)
    ap.add_argument("--segments", action="store_true", help="(b) too")
    ap.add_argument("--pneumatic-30min", action="store_true")
    ap.add_argument("--figures-30min", action="store_true", help="only the 30-minute "
                    "route calibrated with the figures")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--segment-child", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--write-docs", action="store_true", help="only docs/architecture.md's "
                    "block, from the committed JSON")
    args = ap.parse_args(argv)
    if args.write_docs:
        write_docs()
        return
    if args.segment_child:
        print(json.dumps(segment_child(args.segment_child[0], int(args.segment_child[1]))))
        return
    cases = {**CASES, **(PNEUMATIC_30MIN if args.pneumatic_30min else {})}
    if args.figures_30min:
        cases = FIGURES_30MIN
    if args.cases:
        cases = {k: v for k, v in cases.items() if k in args.cases}
    results = {"base": args.base, "head": subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
        check=True).stdout.strip(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "commands": []}
    from benchmarks.reporting import base_tree  # here: a child runs this file on the base tree

    with tempfile.TemporaryDirectory() as tmp:
        trees = {"before": base_tree(args.base, tmp), "after": ROOT}
        for case in cases:  # the kernels compiled before the runs measured
            warm = simulate_args(case, "no-plots", tmp)
            warm[warm.index("--t-end") + 1] = "1"
            child([sys.executable, "-m", "ltdmodel.cli", "simulate", *warm], ROOT)
        for case, (_, _, _, modes) in cases.items():
            for mode in modes:
                row = {"case": case, "mode": mode}
                for label, tree in trees.items():
                    # the 30-minute pneumatic run (~5 min) only through the phases
                    row[label] = one_command(case, mode, tree, tmp,
                                             plain=case not in PNEUMATIC_30MIN)
                    x = row[label]
                    print(case, mode, label, x["phases"]["peak_MB"], x["phases_summary"],
                          "load", x["phases_load"], flush=True)
                results["commands"].append(row)
    if args.segments:
        results["segments"] = segment_rows()
    lines = report(results)
    print("\n".join(lines))
    # imported here, not at the top: the children run this file with another tree on
    # PYTHONPATH, which need not have it
    from benchmarks.reporting import write_results

    write_results(args.out, lines, results)


if __name__ == "__main__":
    main()
