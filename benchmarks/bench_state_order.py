"""Issue 22: the states in the order of the Newton matrix's sparse LU
(ltdmodel.compiler.ordering) against flatten's order, the whole pneumatic stops in one
process.

    PYTHONPATH=. python benchmarks/bench_state_order.py [--cases emergency,full-service]
        [--rounds N] [--out PATH]

Each case (``ltd run emergency-braking --brake pneumatic``'s 212-vehicle train, 80 s, and
``ltd run full-braking --brake pneumatic``'s, 100 s; their 10 ms grid and
``rigs.TOLERANCES``, the fused program on ``LTDMODEL_THREADS``) is compiled twice: in
flatten's order (the order's window 1, the model before) and in the default order.  The
two are integrated alternately ``--rounds`` times: steps, wall and CPU seconds (both
threads), per step, the real-time factor of the wall time, the load average beside
each; then the natural-order LU fill of the Newton matrix's pattern in both orders, and
the braking distance and the largest coupler force of each run against the validated
ones (docs/results/pneumatic_brake.json, made on a 50 ms grid: the same run's interpolated
outputs, the maximum over 5x the times).  Writes ``--out``.txt and .json (default
benchmarks/results/bench_state_order).
"""

import argparse
import json
import os
import sys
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


def case(name, rounds, committed):
    build, t_end = CASES[name]
    train = build()
    t = np.linspace(0.0, t_end, int(round(t_end / rigs.DT)) + 1)
    models = {}
    for label, window in (("flatten's order", 1), ("LU order", DEFAULT)):
        model, s = compiled(build, window)
        ltd.simulate(model, t[:2], progress=False, **rigs.TOLERANCES)  # library built
        models[label] = model
        say(f"{name} {label}: compiled in {s:.1f} s, L+U {lu_fill(model):,} non-zeros")
    rows = []
    for k in range(rounds):
        for label, model in models.items():
            load0 = load()
            res = ltd.simulate(model, t, progress=False, **rigs.TOLERANCES)
            a = rigs.analyse(train, res, t_cmd=0.0)
            n = res.stats["nsteps"]
            row = {"case": name, "order": label, "round": k, "steps": n,
                   "wall_s": res.wall_time, "cpu_s": res.cpu_time,
                   "wall_us_per_step": 1e6 * res.wall_time / n,
                   "cpu_us_per_step": 1e6 * res.cpu_time / n,
                   "real_time_factor": t_end / res.wall_time,
                   "setups": res.stats["nlinsetups"], "nni": res.stats["nniters"],
                   "braking_distance_m": a["braking_distance_m"],
                   "max_coupler_force_kN": a["max_coupler_force_kN"],
                   "max_force_vehicle": a["max_force_vehicle"],
                   "load_before": load0, "load_after": load()}
            rows.append(row)
            say(f"  {label:16s} round {k}: {n:6,} steps, wall {row['wall_s']:6.2f} s "
                f"({row['real_time_factor']:.1f}x real time, {row['wall_us_per_step']:.0f} "
                f"us/step), CPU {row['cpu_s']:6.2f} s ({row['cpu_us_per_step']:.0f} us/step);"
                f" distance {row['braking_distance_m']:.2f} m (validated "
                f"{committed[name]['braking_distance_m']:.2f}), largest force "
                f"{row['max_coupler_force_kN']:.1f} kN behind vehicle "
                f"{row['max_force_vehicle']} (validated "
                f"{committed[name]['max_coupler_force_kN']:.1f}, "
                f"{committed[name]['max_force_vehicle']}); load {load0:.2f}/{load():.2f}")
    for what in ("wall_s", "cpu_s", "wall_us_per_step", "cpu_us_per_step"):
        old = np.mean([r[what] for r in rows if r["order"] == "flatten's order"])
        new = np.mean([r[what] for r in rows if r["order"] == "LU order"])
        say(f"  {what}: LU order / flatten's order {new / old:.3f} (means of {rounds})")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="emergency,full-service")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/results/bench_state_order")
    a = ap.parse_args()
    from ltdmodel.codegen import library

    say(f"bench_state_order ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{os.cpu_count()} cores, shared; {library.threads()} threads; load "
        f"{load():.2f} at the start)")
    committed = {k: v["pneumatic"] for k, v in json.loads(COMMITTED.read_text()).items()}
    rows = [r for name in a.cases.split(",") for r in case(name, a.rounds, committed)]
    Path(a.out + ".txt").write_text("\n".join(lines) + "\n")
    Path(a.out + ".json").write_text(json.dumps({"rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
