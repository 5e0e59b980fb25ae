"""Issue 23: a user's routed train as cheap per IDAS step as the validated one.

    PYTHONPATH=. python benchmarks/bench_route_step.py [--window S] [--t-end S]

In one process, with the machine's load (os.getloadavg) before each measurement:

1. the pattern of IDAS's Newton matrix (d res / d [x; z] plus the identity) of each model
   and its LU fill in the natural order (csparse, the project's linear solver, factorises
   in the order the compiler lays out the unknowns; scipy's splu with
   ``permc_spec="NATURAL"`` and no pivoting stands in for it) and with COLAMD;
2. whole runs: the 212-vehicle full-braking study (``studies.rigs.build_train``, its
   100 s on its 0.01 s grid with its TOLERANCES and step0) and the 2+100+1+100
   distributed-power consist studies/consists/dp_2p100p1p100.toml with its graded, curved
   route, ``--t-end`` s (default 300, its whole schedule) on the 0.05 s grid of ``ltd
   simulate``: cost per IDAS step (wall time / steps), their ratio (target <= 1.5; if it
   lies within 0.15 of the target both runs are measured once more, the machine being
   shared and noisy) and the DP run against real time (target: at least 5x faster);
3. ``--window`` s windows (default 30): the full brake from 0 s and the DP consist from
   90 s (its service application at 100 s and the release at 125 s), restarted from the
   states of the whole run at 90 s, in this formulation, in the former one (each vehicle's
   position ``s_head - offset``, the vehicle's body force an algebraic unknown) and with
   one of the two changes each, and on level tangent track.

Every run splits its cost with the integrator's ``record_time`` statistics (``t_proc_daeF``
residual, ``t_proc_jacF`` Jacobian; CPU time); the rest of a step's wall time is IDAS and
the linear solver.  Default backend (compiled grouped C kernels, cached).  Writes
benchmarks/results/bench_route_step.txt and .json.
"""

import argparse
import inspect
import json
import os
import time
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from ltdmodel.components.train import train as train_module
from ltdmodel.components.train.spec import TOLERANCES
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track
from ltdmodel.components.vehicles.vehicle import G
from ltdmodel.studies import rigs

import ltdmodel as ltd
from ltdmodel.compiler import definitions
from ltdmodel.modelling.component import Component

HERE = Path(__file__).parent
OUT = HERE / "results" / "bench_route_step"
CONSIST = HERE.parent / "studies" / "consists" / "dp_2p100p1p100.toml"
DT = 0.05
WINDOW_START = 90.0
TARGET_RATIO, TARGET_REAL_TIME = 1.5, 5.0

lines = []


def say(text):
    print(text, flush=True)
    lines.append(text)


def load():
    return round(os.getloadavg()[0], 2)


def grid(t0, t1, dt):
    return np.linspace(t0, t1, int(round((t1 - t0) / dt)) + 1)


# -- the former formulation, rebuilt for the measurement ------------------------------------

class HeadOffsetTrackForce(Component):
    """The track force before issue 23: the vehicle at ``s_head - offset`` (an expression
    of the head's distance, so every vehicle's row reads the head's state)."""

    def __init__(self, name, track, *, mass, position, speed_width=0.05):
        super().__init__(name)
        builder = inspect.currentframe().f_back.f_locals  # Train.__init__'s locals
        s = builder["s_head"] + (position - builder["s0"])  # = s_head - offset_k
        fl = self.add_flange("flange", "on the vehicle body")
        v = fl.v
        weight_kN = mass * G / 1000.0
        F_grade = -weight_kN * track.grade_at(s)
        F_curve = -weight_kN * track.curve_at(s) * v / ca.sqrt(v * v + speed_width**2)
        self.equation(fl.f == -(F_grade + F_curve))
        for out in ("gradient", "position"):
            self.output(out, s, "-", "")
        self.output("grade_force", F_grade, "N", "")
        self.output("curve_force", F_curve, "N", "")


def dp_model(*, route=True, own_position=True, explicit_body_force=True):
    """The DP consist compiled with the chosen formulation of its track forces."""
    saved = train_module.TrackForce, definitions._sum_candidates
    try:
        if not own_position:
            train_module.TrackForce = HeadOffsetTrackForce
        if not explicit_body_force:  # a sum of three flange forces left implicit
            definitions._sum_candidates = lambda r, var_of: ()
        kw = {} if route else {"track": Track()}
        return ltd.compile(Train.from_toml(CONSIST, **kw))
    finally:
        train_module.TrackForce, definitions._sum_candidates = saved


VARIANTS = {
    "DP route": {},
    "DP route, former (s_head - offset, body force algebraic)":
        {"own_position": False, "explicit_body_force": False},
    "DP route, own position, body force algebraic": {"explicit_body_force": False},
    "DP route, s_head - offset, body force explicit": {"own_position": False},
    "DP level track": {"route": False},
}


# -- measurements ------------------------------------------------------------------------

def pattern(model):
    """Newton-matrix size, non-zeros, the densest column and the natural/COLAMD LU fill."""
    X = ca.vertcat(model.x, model.z)
    S = ca.jacobian(ca.vertcat(model.ode, model.alg), X).sparsity() + ca.Sparsity.diag(
        X.numel())
    r, c = S.get_triplet()
    A = sp.csc_matrix((np.random.default_rng(0).uniform(-1, 1, len(r)), (r, c)),
                      shape=S.shape)
    A = sp.csc_matrix(A + 20.0 * sp.identity(A.shape[0]))  # a value pattern, no pivoting
    per_col = np.diff(A.indptr)
    names = list(model.state_names) + list(model.alg_names)
    fill = {}
    for order in ("NATURAL", "COLAMD"):
        lu = sla.splu(A, permc_spec=order, diag_pivot_thresh=0.0)
        fill[order] = int(lu.L.nnz + lu.U.nnz)
    return {"n": int(A.shape[0]), "states": model.nx, "algebraics": model.nz,
            "nnz": int(A.nnz), "max_per_column": int(per_col.max()),
            "densest_column": names[int(per_col.argmax())],
            "lu_natural": fill["NATURAL"], "lu_colamd": fill["COLAMD"]}


def step_cost(model, t, **kw):
    """One run on the grid t: steps, wall time per step and its split."""
    l0 = load()
    opts = dict(TOLERANCES, record_time=True)
    opts.update(kw.pop("options", {}))
    res = ltd.simulate(model, t, progress=False, **opts, **kw)
    st = res.stats
    n = st["nsteps"]
    t_res, t_jac = st.get("t_proc_daeF", 0.0), st.get("t_proc_jacF", 0.0)
    return res, {
        "load": l0, "t0_s": float(t[0]), "t1_s": float(t[-1]), "steps": n,
        "residuals": st["nfevals"], "jacobians": st["nlinsetups"], "wall_s": res.wall_time,
        "backend": st["backend"], "ms_per_step": 1e3 * res.wall_time / n,
        "residual_us_per_call": 1e6 * t_res / max(st.get("n_call_daeF", 0), 1),
        "jacobian_us_per_call": 1e6 * t_jac / max(st.get("n_call_jacF", 0), 1),
        "residual_us_per_step": 1e6 * t_res / n, "jacobian_us_per_step": 1e6 * t_jac / n,
        "rest_us_per_step": 1e6 * (res.wall_time - t_res - t_jac) / n}


def show(label, r):
    say(f"  {label}, {r['t0_s']:g}-{r['t1_s']:g} s: {r['steps']} steps in {r['wall_s']:.3f} s, "
        f"{r['ms_per_step']:.3f} ms per step (load {r['load']:.2f}); residual "
        f"{r['residual_us_per_step']:.0f} us ({r['residuals']} calls, "
        f"{r['residual_us_per_call']:.0f} us each), Jacobian {r['jacobian_us_per_step']:.0f} us "
        f"({r['jacobians']} calls, {r['jacobian_us_per_call']:.0f} us each), IDAS + linear "
        f"solver {r['rest_us_per_step']:.0f} us")


def whole_runs(ref, dp, t_end, attempt):
    say(f"== whole runs (run {attempt}) ==")
    _, r_ref = step_cost(ref, grid(0.0, rigs.T_END, rigs.DT), options=rigs.TOLERANCES)
    show("full-braking study 212", r_ref)
    res, r_dp = step_cost(dp, grid(0.0, t_end, DT))
    show("DP 2+100+1+100 with its route", r_dp)
    r_dp["faster_than_real_time"] = t_end / r_dp["wall_s"]
    r_dp["final_speed_kmh"] = 3.6 * float(res["veh1.v"][-1])
    r_dp["head_distance_m"] = float(res["s_head"][-1] - res["s_head"][0])
    ratio = r_dp["ms_per_step"] / r_ref["ms_per_step"]
    say(f"  ratio per step DP / full braking: {ratio:.2f} (target <= {TARGET_RATIO}); DP "
        f"{t_end:g} s run {r_dp['faster_than_real_time']:.1f}x faster than real time "
        f"(target >= {TARGET_REAL_TIME:g}x); head {r_dp['head_distance_m']:.0f} m, final "
        f"speed {r_dp['final_speed_kmh']:.1f} km/h")
    return res, {"full_braking": r_ref, "dp": r_dp, "ratio": ratio}


def windows(ref, dps, start, window):
    """Windows of the full brake from 0 and of each DP variant from the whole run's
    state at WINDOW_START."""
    say(f"== {window:g} s windows ==")
    out = {}
    _, out["full-braking study 212"] = step_cost(ref, grid(0.0, window, rigs.DT),
                                                 options=rigs.TOLERANCES)
    show("full-braking study 212", out["full-braking study 212"])
    t = grid(WINDOW_START, WINDOW_START + window, DT)
    for label, model in dps.items():
        initial = {n: v for n, v in start.items() if n in model.state_names}
        _, out[label] = step_cost(model, t, initial=initial)
        show(label, out[label])
    ref_ms = out["full-braking study 212"]["ms_per_step"]
    for label in dps:
        say(f"  ratio {label} / full braking: {out[label]['ms_per_step'] / ref_ms:.2f}")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=float, default=30.0)
    ap.add_argument("--t-end", type=float, default=300.0)
    args = ap.parse_args()
    say(f"bench_route_step ({time.strftime('%Y-%m-%d %H:%M', time.localtime())}), load "
        f"{load():.2f} at the start; DP: tolerances {TOLERANCES}, {DT:g} s grid; full "
        f"braking: {rigs.TOLERANCES}, {rigs.DT:g} s grid")
    tb = time.perf_counter()
    ref = ltd.compile(rigs.build_train())
    say(f"  built full-braking study 212: {time.perf_counter() - tb:.1f} s")
    dps = {}
    for label, kw in VARIANTS.items():
        tb = time.perf_counter()
        dps[label] = dp_model(**kw)
        say(f"  built {label}: {time.perf_counter() - tb:.1f} s")
    say("== Newton matrix d res / d [x; z] + I: pattern and LU fill ==")
    patterns = {"full-braking study 212": pattern(ref)}
    patterns.update({label: pattern(m) for label, m in dps.items()})
    for label, p in patterns.items():
        say(f"  {label}: {p['states']} states + {p['algebraics']} algebraic, {p['nnz']} "
            f"non-zeros, densest column {p['max_per_column']} ({p['densest_column']}); L+U "
            f"{p['lu_natural']} in the natural order, {p['lu_colamd']} with COLAMD")
    res, first = whole_runs(ref, dps["DP route"], args.t_end, 1)
    runs = [first]
    if abs(first["ratio"] - TARGET_RATIO) < 0.15:
        runs.append(whole_runs(ref, dps["DP route"], args.t_end, 2)[1])
    k = int(np.argmin(np.abs(res.t - WINDOW_START)))
    start = {n: float(res[n][k]) for n in dps["DP route"].state_names}
    win = windows(ref, dps, start, args.window)
    say(f"load {load():.2f} at the end")
    OUT.parent.mkdir(exist_ok=True)
    OUT.with_suffix(".txt").write_text("\n".join(lines) + "\n")
    OUT.with_suffix(".json").write_text(json.dumps(
        {"patterns": patterns, "whole_runs": runs, "windows": win,
         "window_start_s": WINDOW_START, "window_s": args.window,
         "targets": {"ratio": TARGET_RATIO, "faster_than_real_time": TARGET_REAL_TIME}},
        indent=1) + "\n")


if __name__ == "__main__":
    main()
