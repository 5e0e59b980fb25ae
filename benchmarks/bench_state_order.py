"""Issue 22: the states in the order of the Newton matrix's sparse LU
(ltdmodel.compiler.ordering) against flatten's order, the whole pneumatic stops in one
process.

    PYTHONPATH=. python benchmarks/bench_state_order.py [--cases emergency,full-service]
        [--rounds N] [--out PATH] [--write-docs]

Each case (``ltd run emergency-braking --brake pneumatic``'s 212-vehicle train, 80 s, and
``ltd run full-braking --brake pneumatic``'s, 100 s; their 10 ms grid and
``rigs.TOLERANCES``, the fused program on ``LTDMODEL_THREADS``) is compiled twice: in
flatten's order (the order's window 1, the model before) and in the default order.  The
two are integrated alternately ``--rounds`` times, round k from the initial speed
79.6 + k 1e-5 km/h (every vehicle's; a change in the seventh digit, as
benchmarks/bench_standstill.py makes, that moves the run by rounding only): steps, wall
and CPU seconds (both
threads), per step, the real-time factor of the wall time, the load average beside
each; then the natural-order LU fill of the Newton matrix's pattern in both orders, and
the braking distance and the largest coupler force of each run against the validated
ones (docs/results/pneumatic_brake.json, made on a 50 ms grid: the same run's interpolated
outputs, the maximum over 5x the times), and IDAS's step count every 4 s of each run
(where the steps are taken).  Writes ``--out``.txt and .json (default
benchmarks/results/bench_state_order); ``--write-docs`` writes docs/architecture.md's
block "The states' order for the sparse LU" from the committed JSON (:func:`render_docs`).
"""

import argparse
import json
import os
import re
import sys
import threading
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

sys.path.insert(0, str(Path(__file__).parent))
import casadi as ca  # noqa: E402
from ltdmodel.studies import emergency_braking, rigs  # noqa: E402

import ltdmodel as ltd  # noqa: E402
from ltdmodel.compiler import ordering  # noqa: E402

#: case -> (train builder, simulated s)
CASES = {"emergency": (lambda: emergency_braking.build("wedge", None, brake="pneumatic"),
                       emergency_braking.T_END),
         "full-service": (lambda: rigs.build_train("wedge", None, brake="pneumatic"),
                          rigs.T_END)}
COMMITTED = Path(__file__).parents[1] / "docs" / "results" / "pneumatic_brake.json"
lines = []


def say(text):
    print(text, flush=True)
    lines.append(text)


def load():
    return os.getloadavg()[0]


def lu_fill(model):
    """L + U non-zeros (the diagonal once) of the natural-order LU with diagonal pivots
    of the Newton matrix's pattern (values that cancel nowhere), as csparse's."""
    r, c = ca.jacobian_sparsity(model.ode, model.x).get_triplet()
    n = model.nx
    A = sp.csc_matrix((np.full(len(r), 1e-3), (r, c)), shape=(n, n)) + sp.eye(n, format="csc")
    lu = sla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0)
    return lu.L.nnz + lu.U.nnz - n


def compiled(build, window):
    ordering.WINDOW = window
    try:
        t0 = time.perf_counter()
        model = ltd.compile(build())
        return model, time.perf_counter() - t0
    finally:
        ordering.WINDOW = DEFAULT


DEFAULT = ordering.WINDOW


def watched(model, t, initial, options):
    """``ltd.simulate`` of the run, with IDAS's step count at each whole second (polled
    from another thread every 50 ms while it runs: ``simulate.live_stats``'s source)."""
    from ltdmodel.solvers import simulate as sim

    box, seen = {}, []
    th = threading.Thread(target=lambda: box.update(res=ltd.simulate(
        model, t, initial=initial, progress=False, **{**rigs.TOLERANCES, **options})))
    th.start()
    while th.is_alive():
        for run in list(sim._RUNNING.values()):
            try:
                st = run.stats()
                seen.append((float(st.get("tcur", 0.0)), int(st["nsteps"])))
            except (RuntimeError, KeyError):
                pass
        time.sleep(0.05)
    th.join()
    res = box["res"]
    seen.append((float(t[-1]), res.stats["nsteps"]))
    seen.sort()
    ts, ns = np.array(seen).T
    marks = np.arange(0.0, t[-1] + 0.5, HISTORY_S)
    history = [int(ns[min(np.searchsorted(ts, m), len(ns) - 1)]) for m in marks]
    return res, history


#: s: the step counts' spacing in time (the part of the run that takes the steps)
HISTORY_S = 4.0
#: km/h: the studies' initial speed and the change of it from round to round
BASE_SPEED, SPEED_STEP = 79.6, 1e-5
#: the two orders compared (labels)
ORDERS = ("flatten's order", "LU order")
#: the vehicles' speed states
VELOCITY = re.compile(r"veh\d+\.v$")


def case(name, rounds, committed, settings=(), window=None, orders=ORDERS):
    build, t_end = CASES[name]
    truncated = window is not None and window < t_end
    t_end = window if truncated else t_end
    train = build()
    t = np.linspace(0.0, t_end, int(round(t_end / rigs.DT)) + 1)
    models, fills = {}, {}
    for label, w in zip(ORDERS, (1, DEFAULT)):
        model, s = compiled(build, w)
        ltd.simulate(model, t[:2], progress=False, **rigs.TOLERANCES)  # library built
        models[label], fills[label] = model, lu_fill(model)
        say(f"{name} {label}: compiled in {s:.1f} s, L+U {fills[label]:,} non-zeros")
    runs = [(label, model, {}) for label, model in models.items() if label in orders] + [
        ("LU order, " + ", ".join(f"{k} {v}" for k, v in extra.items()), models["LU order"],
         extra) for extra in settings]
    rows = []
    for k in range(rounds):
        speed = BASE_SPEED + k * SPEED_STEP
        for label, model, extra in runs:
            load0 = load()
            initial = {n: speed / 3.6 for n in model.state_names if VELOCITY.match(n)}
            res, history = watched(model, t, initial, extra)
            a = (dict.fromkeys(("braking_distance_m", "max_coupler_force_kN",
                                "max_force_vehicle")) if truncated
                 else rigs.analyse(train, res, t_cmd=0.0))
            n = res.stats["nsteps"]
            row = {"case": name, "order": label, "round": k, "speed_kmh": speed, "steps": n,
                   "wall_s": res.wall_time, "cpu_s": res.cpu_time,
                   "wall_us_per_step": 1e6 * res.wall_time / n,
                   "cpu_us_per_step": 1e6 * res.cpu_time / n,
                   "real_time_factor": t_end / res.wall_time,
                   "setups": res.stats["nlinsetups"], "nni": res.stats["nniters"],
                   "braking_distance_m": a["braking_distance_m"],
                   "max_coupler_force_kN": a["max_coupler_force_kN"],
                   "max_force_vehicle": a["max_force_vehicle"],
                   "options": extra, "steps_by_time": history,
                   "l_plus_u": fills["LU order" if extra else label],
                   "load_before": load0, "load_after": load()}
            rows.append(row)
            say(f"  {label:16s} round {k} ({speed:.5f} km/h): {n:6,} steps, wall "
                f"{row['wall_s']:6.2f} s "
                f"({row['real_time_factor']:.1f}x real time, {row['wall_us_per_step']:.0f} "
                f"us/step), CPU {row['cpu_s']:6.2f} s ({row['cpu_us_per_step']:.0f} us/step);"
                + (f" the first {t_end:g} s; load {load0:.2f}/{load():.2f}" if truncated else
                   f" distance {row['braking_distance_m']:.2f} m (validated "
                f"{committed[name]['braking_distance_m']:.2f}), largest force "
                f"{row['max_coupler_force_kN']:.1f} kN behind vehicle "
                f"{row['max_force_vehicle']} (validated "
                f"{committed[name]['max_coupler_force_kN']:.1f}, "
                f"{committed[name]['max_force_vehicle']}); load {load0:.2f}/{load():.2f}"))
    for label, _, _ in runs:
        say(f"  {label:16s} steps every {HISTORY_S:g} s (round 0): " + " ".join(
            str(v) for v in next(r for r in rows if r["order"] == label)["steps_by_time"]))
    for what in ("wall_s", "cpu_s", "wall_us_per_step", "cpu_us_per_step"):
        if set(ORDERS) - set(orders):
            break
        old = np.mean([r[what] for r in rows if r["order"] == "flatten's order"])
        new = np.mean([r[what] for r in rows if r["order"] == "LU order"])
        say(f"  {what}: LU order / flatten's order {new / old:.3f} (means of {rounds})")
    return rows


DOC = Path(__file__).parents[1] / "docs" / "architecture.md"
BEGIN, END = "<!-- bench_state_order:begin -->", "<!-- bench_state_order:end -->"
RESULTS_DIR = Path(__file__).parent / "results"
#: the committed runs the docs' block is made of: (file stem, what the run was)
RUNS = (("bench_state_order", "the whole stops, both orders alternated, 2 threads"),
        ("bench_state_order_window", "the first 20 s, both orders alternated, 1 thread "
         "(`LTDMODEL_THREADS=1 ... --window 20 --rounds 3`: the cleanest CPU per step)"),
        ("bench_state_order_bdf2", "the whole emergency in the LU order with "
         "`max_multistep_order` 2, 2 threads (`--orders '' --settings ...`)"),
        ("bench_state_order_quiet", "the whole emergency, both orders and "
         "`max_multistep_order` 2 in the LU order alternated, 2 threads, at the session's "
         "lowest load (`--cases emergency --rounds 2 --settings ...`)"))
#: s: the times of the step counts the docs' block quotes
QUOTED_TIMES = (20.0, 24.0, 36.0, 48.0)


def results():
    """The committed JSON of each of :data:`RUNS` (stem -> dict)."""
    return {stem: json.loads((RESULTS_DIR / f"{stem}.json").read_text()) for stem, _ in RUNS}


def mean_ratio(rows, case_name, key):
    """LU order / flatten's order of the mean of ``key`` over the case's rounds."""
    def mean(label):
        return np.mean([r[key] for r in rows if r["case"] == case_name and r["order"] == label])
    return mean("LU order") / mean("flatten's order")


def _opt(v, fmt):
    return "-" if v is None else format(v, fmt)


def render_run(d, title):
    rows = d["rows"]
    loads = [r[k] for r in rows for k in ("load_before", "load_after")]
    out = [f"*{title}* ({d['date']}, load average {min(loads):.1f}-{max(loads):.1f}):", "",
           "| case | order | L + U | round | steps | wall (s) | real time / wall | CPU (s) "
           "| CPU us per step | distance (m) | largest force (kN, vehicle) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        force = (f"{r['max_coupler_force_kN']:.1f} ({r['max_force_vehicle']})"
                 if r["max_coupler_force_kN"] is not None else "-")
        out.append(f"| {r['case']} | {r['order']} | {r['l_plus_u']:,} | {r['round']} | "
                   f"{r['steps']:,} | {r['wall_s']:.2f} | {r['real_time_factor']:.1f}x | "
                   f"{r['cpu_s']:.2f} | {r['cpu_us_per_step']:.0f} | "
                   f"{_opt(r['braking_distance_m'], '.2f')} | {force} |")
    out.append("")
    for c in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == c]
        labels = list(dict.fromkeys(r["order"] for r in mine))
        hist = {r["order"]: r["steps_by_time"] for r in mine if r["round"] == 0}
        times = [q for q in QUOTED_TIMES if int(q / d["history_s"]) < len(hist[labels[0]])]
        at = "; ".join(f"{label} " + " / ".join(f"{h[int(q / d['history_s'])]:,}"
                                                for q in times)
                       for label, h in hist.items())
        head = (f"LU order / flatten's order (means of "
                f"{len([r for r in mine if r['order'] == 'LU order'])}): steps "
                f"{mean_ratio(rows, c, 'steps'):.3f}, wall {mean_ratio(rows, c, 'wall_s'):.3f}, "
                f"CPU {mean_ratio(rows, c, 'cpu_s'):.3f}, CPU per step "
                f"{mean_ratio(rows, c, 'cpu_us_per_step'):.3f}; " if set(ORDERS) <= set(labels)
                else "")
        out.append(f"* {c}: {head}steps taken by " + ", ".join(f"{q:g}" for q in times)
                   + f" s in round 0: {at}.")
    return out


def render_docs(runs):
    """docs/architecture.md's block "The states' order for the sparse LU" from the
    committed JSON of :data:`RUNS` (:func:`results`)."""
    out = ["(Generated from benchmarks/results/bench_state_order*.json by `PYTHONPATH=. "
           "python benchmarks/bench_state_order.py --write-docs`; the fused program, the "
           "shared 2-core machine; round k starts at 79.6 + k 1e-5 km/h.)", ""]
    for stem, title in RUNS:
        out += render_run(runs[stem], title) + [""]
    return "\n".join(out).rstrip()


def write_docs():
    """Replace the block between BEGIN and END in docs/architecture.md."""
    text = DOC.read_text()
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    DOC.write_text(head + BEGIN + "\n" + render_docs(results()) + "\n" + END + tail)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="emergency,full-service")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--window", type=float, default=None,
                    help="s: integrate only this much of each case (no stop analysed)")
    ap.add_argument("--orders", default=",".join(ORDERS),
                    help="the orders run (comma-separated; empty: the settings only)")
    ap.add_argument("--settings", default="[]",
                    help="JSON list of IDAS settings also run in the LU order, each round")
    ap.add_argument("--out", default="benchmarks/results/bench_state_order")
    ap.add_argument("--write-docs", action="store_true",
                    help="write docs/architecture.md's block from the committed JSON, run "
                         "nothing")
    a = ap.parse_args()
    if a.write_docs:
        return write_docs()
    from ltdmodel.codegen import library

    start = time.time()
    say(f"bench_state_order ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(start))}, "
        f"{os.cpu_count()} cores, shared; {library.threads()} threads; load "
        f"{load():.2f} at the start)")
    committed = {k: v["pneumatic"] for k, v in json.loads(COMMITTED.read_text()).items()}
    rows = [r for name in a.cases.split(",")
            for r in case(name, a.rounds, committed, json.loads(a.settings), a.window,
                          a.orders.split(","))]
    Path(a.out + ".txt").write_text("\n".join(lines) + "\n")
    Path(a.out + ".json").write_text(json.dumps({
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(start)),
        "threads": library.threads(), "history_s": HISTORY_S, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
