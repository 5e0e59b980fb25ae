"""Issue 22: where a whole pneumatic brake run's time goes, beside the calibrated brake.

    PYTHONPATH=. python benchmarks/bench_pneumatic_profile.py [--wagons N]
        [--cases full-service,emergency] [--brakes calibrated,pneumatic] [--out PATH]

In one process, for each case (the studies' trains: ``ltd run full-braking``, 100 s, and
``ltd run emergency-braking``, 80 s, on their 10 ms grids with ``rigs.TOLERANCES``) and
brake model, one whole run with IDAS's ``record_time`` statistics:

* IDAS's counts: steps, residual evaluations (nre), Newton iterations (nni, one linear
  solve each), linear setups (= Jacobian evaluations and LU factorisations), error-test
  (netf) and convergence (ncfn) failures;
* the CPU time of the residual kernel calls and of the Jacobian calls (count, us each);
* the linear solver timed in isolation on the model's own Newton matrix
  ``cj I - d ode / d xs`` at the run's state at ``--at`` s (csparse, as IDAS uses it:
  numeric factorisation and one solve, each repeated, us each), times the run's counts;
* the rest of the run's CPU time: IDAS's own work and CasADi's interface;
* the residual's compiled kernels one by one (template, instances, SX instructions, maths
  calls per instance, us per call of the kernel over all its instances, timed alone on the
  run's state at ``--at`` s): the rest of a residual call is the MX glue (gathers, copies).

CPU time of this process (``Result.cpu_time``; the machine is shared), the machine's load
average beside each run.  Writes ``--out``.txt and .json (default
benchmarks/results/bench_pneumatic_profile).
"""

import argparse
import collections
import json
import os
import time
from pathlib import Path

import casadi as ca
import numpy as np
from ltdmodel.studies import emergency_braking, rigs

import ltdmodel as ltd
from ltdmodel.codegen.library import grouped_key, grouped_library_functions
from ltdmodel.config import GROUPED_FLAGS, cache_dir

#: s: the simulated span of each study
T_END = {"full-service": rigs.T_END, "emergency": emergency_braking.T_END}
REPEAT = 200  # timed repetitions of each linear-solver operation
#: the maths library's calls and the divisions, counted per template instance
MATHS = {getattr(ca, "OP_" + n): n.lower() for n in (
    "EXP", "LOG", "LOG1P", "EXPM1", "TANH", "POW", "CONSTPOW", "SQRT", "DIV")}

lines = []


def say(text):
    print(text, flush=True)
    lines.append(text)


def build(case, brake, wagons):
    if case == "full-service":
        return rigs.build_train("wedge", wagons, brake=brake)
    return emergency_braking.build("wedge", wagons, brake=brake)


def newton_matrix(model, xs, p, t, cj):
    """IDAS's Newton matrix of the scaled ODE at ``xs`` (no algebraics here): cj I - J."""
    _, jacF = grouped_library_functions(model)
    J = jacF(t, xs, np.zeros(model.nz), p, np.zeros(0))[0]
    return cj * ca.DM.eye(model.nx) - J


def _timed_call(f, inputs, repeat, batches=5):
    """CPU s per evaluation of ``f`` on the numpy ``inputs`` through its C buffer (no
    Python conversions inside the timed loop): the least of ``batches`` batches of
    ``repeat`` calls, so that the other sessions of the shared machine count least."""
    buf, ev = f.buffer()
    keep = [np.ascontiguousarray(v, dtype=float) for v in inputs]
    for i, v in enumerate(keep):
        if v.size:
            buf.set_arg(i, memoryview(v))
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    for i, o in enumerate(outs):
        if o.size:
            buf.set_res(i, memoryview(o))
    ev()
    best = float("inf")
    for _ in range(batches):
        c0 = time.process_time()
        for _ in range(repeat):
            ev()
        best = min(best, (time.process_time() - c0) / repeat)
    return best


def call_costs(model, xs, t, repeat=200):
    """us per call of the compiled library's residual (daeF) and Jacobian (jacF) alone at
    the scaled state ``xs``: the least of five batches (:func:`_timed_call`)."""
    daeF, jacF = grouped_library_functions(model)
    args = [np.array([t]), xs, np.zeros(model.nz), model.parameter_vector(), np.zeros(0)]
    return (1e6 * _timed_call(daeF, args, repeat),
            1e6 * _timed_call(jacF, args, max(repeat // 4, 10)))


def time_linear_solver(M, repeat=REPEAT, columns=41):
    """us per numeric factorisation and per solve of csparse on M, as IDAS's interface
    calls them (C, no Python per call): ``solve(M, B)`` of one right-hand side costs a
    factorisation and a solve, of ``columns`` one factorisation and ``columns`` solves
    (csparse's symbolic analysis in the natural order is a few us)."""
    A = ca.MX.sym("A", M.sparsity())
    n = M.shape[0]
    rng = np.random.default_rng(0)
    per = {}
    for k in (1, columns):
        B = ca.MX.sym("B", n, k)
        f = ca.Function("f", [A, B], [ca.solve(A, B, "csparse")])
        per[k] = _timed_call(f, [np.array(M.nonzeros()), rng.uniform(-1, 1, n * k)],
                             repeat)
    solve = (per[columns] - per[1]) / (columns - 1)
    return 1e6 * (per[1] - solve), 1e6 * solve


def kernel_costs(model, xs, t, repeat=1000):
    """Rows (template, instances, SX instructions, maths calls, us per kernel call) of the
    compiled residual kernels at the scaled state ``xs``, the inputs gathered as the
    library gathers them (ltdmodel.compiler.grouping.GroupedDAE.expressions)."""
    g_dae = model.grouped
    lib = str(cache_dir() / f"ltd_{grouped_key(model, 'gcc', GROUPED_FLAGS, True)}.so")
    W = np.concatenate([xs * model.state_nominal, np.zeros(model.nz),
                        model.parameter_vector(), [t], g_dae.constants])
    rows = []
    for level in g_dae.levels:
        parts = []
        for gi in level:
            g = g_dae.groups[gi]
            f = g.template
            inp = W[g.gather] if g.n_in else np.zeros((0, g.n))
            parts.append(np.array(f.map(g.n, "serial")(inp)).ravel(order="F"))
            ops = collections.Counter(f.instruction_id(k) for k in range(f.n_instructions()))
            us = float("nan")
            if g.n_in:
                try:
                    k = ca.external(f"ltd{grouped_key(model, 'gcc', GROUPED_FLAGS, True)}_"
                                    f"{g.name}_res", lib)
                except RuntimeError:  # a template left to CasADi's map
                    k = None
                if k is not None:
                    n_k = k.size1_in(0)
                    gather = np.hstack([g.gather, np.repeat(g.gather[:, -1:], n_k - g.n, 1)])
                    us = 1e6 * _timed_call(k, [W[gather].T.ravel(order="F")], repeat)
            rows.append({"template": g.name, "n": g.n, "instructions": f.n_instructions(),
                         "calls": {MATHS[o]: c for o, c in ops.items() if o in MATHS},
                         "us_per_call": us})
        W = np.concatenate([W] + parts)
    return sorted(rows, key=lambda r: -np.nan_to_num(r["us_per_call"]))


def profile(case, brake, wagons, at):
    tb = time.perf_counter()
    model = ltd.compile(build(case, brake, wagons))
    build_s = time.perf_counter() - tb
    t = np.linspace(0.0, T_END[case], int(round(T_END[case] / rigs.DT)) + 1)
    load0 = os.getloadavg()
    res = ltd.simulate(model, t, progress=False, record_time=True, **rigs.TOLERANCES)
    load1 = os.getloadavg()
    st = res.stats
    k = int(np.argmin(np.abs(t - at)))
    xs = res.x[:, k] / model.state_nominal
    # cj = alpha / h of a typical step: the run's mean step (BDF order ~2)
    h = T_END[case] / st["nsteps"]
    M = newton_matrix(model, xs, model.parameter_vector(), float(t[k]), 2.0 / h)
    fact_us, solve_us = time_linear_solver(M)
    kernels = kernel_costs(model, xs, float(t[k]))
    res_alone, jac_alone = call_costs(model, xs, float(t[k]))
    n = st["nsteps"]
    t_res, t_jac = st.get("t_proc_daeF", 0.0), st.get("t_proc_jacF", 0.0)
    n_res, n_jac = int(st.get("n_call_daeF", 0)), int(st.get("n_call_jacF", 0))
    lin_fact = st["nlinsetups"] * fact_us * 1e-6
    lin_solve = st["nniters"] * solve_us * 1e-6
    rest = res.cpu_time - t_res - t_jac - lin_fact - lin_solve
    return {
        "case": case, "brake": brake, "nx": model.nx, "nz": model.nz,
        "nnz_newton": int(M.nnz()), "build_s": build_s, "backend": st.get("backend"),
        "load_before": load0[0], "load_after": load1[0],
        "wall_s": res.wall_time, "cpu_s": res.cpu_time,
        "real_time_factor_cpu": T_END[case] / res.cpu_time,
        "steps": n, "nre": int(st["nfevals"]), "nni": int(st["nniters"]),
        "nsetups": int(st["nlinsetups"]), "netf": int(st["netfails"]),
        "ncfn": int(st["nncfails"]),
        "residual_calls": n_res, "residual_us_each": 1e6 * t_res / max(n_res, 1),
        "residual_s": t_res,
        "jacobian_calls": n_jac, "jacobian_us_each": 1e6 * t_jac / max(n_jac, 1),
        "jacobian_s": t_jac,
        "lu_factor_us_each": fact_us, "lu_solve_us_each": solve_us,
        "lu_factor_s": lin_fact, "lu_solve_s": lin_solve, "idas_rest_s": rest,
        "us_per_step": {"residual": 1e6 * t_res / n, "jacobian": 1e6 * t_jac / n,
                        "lu_factor": 1e6 * lin_fact / n, "lu_solve": 1e6 * lin_solve / n,
                        "idas_rest": 1e6 * rest / n, "total": 1e6 * res.cpu_time / n},
        "kernels": kernels,
        "residual_alone_us": res_alone, "jacobian_alone_us": jac_alone,
        "kernels_us_per_call": float(np.nansum([r["us_per_call"] for r in kernels])),
    }


def show(r):
    u = r["us_per_step"]
    say(f"{r['case']} {r['brake']}: nx {r['nx']}, nz {r['nz']}, Newton matrix {r['nnz_newton']} "
        f"non-zeros; {r['steps']} steps, CPU {r['cpu_s']:.2f} s ({r['real_time_factor_cpu']:.1f}x "
        f"real time), wall {r['wall_s']:.2f} s, load {r['load_before']:.2f}/{r['load_after']:.2f}")
    say(f"  IDAS: nre {r['nre']} ({r['nre'] / r['steps']:.2f}/step), nni {r['nni']} "
        f"({r['nni'] / r['steps']:.2f}/step), nsetups = Jacobians {r['nsetups']} "
        f"({r['nsetups'] / r['steps']:.3f}/step), netf {r['netf']}, ncfn {r['ncfn']}")
    say(f"  residual {r['residual_calls']} calls x {r['residual_us_each']:.0f} us = "
        f"{r['residual_s']:.2f} s; Jacobian {r['jacobian_calls']} x "
        f"{r['jacobian_us_each']:.0f} us = {r['jacobian_s']:.2f} s; csparse factorisation "
        f"{r['lu_factor_us_each']:.0f} us x {r['nsetups']} = {r['lu_factor_s']:.2f} s, solve "
        f"{r['lu_solve_us_each']:.1f} us x {r['nni']} = {r['lu_solve_s']:.2f} s; IDAS and "
        f"CasADi the rest {r['idas_rest_s']:.2f} s")
    say(f"  us per step: residual {u['residual']:.0f}, Jacobian {u['jacobian']:.0f}, LU "
        f"factorisation {u['lu_factor']:.0f}, LU solves {u['lu_solve']:.0f}, IDAS rest "
        f"{u['idas_rest']:.0f}; total {u['total']:.0f}")
    say(f"  residual kernels alone: {r['kernels_us_per_call']:.0f} us of the "
        f"{r['residual_us_each']:.0f} us call (the rest: gathers and copies); the residual "
        f"call alone {r['residual_alone_us']:.0f} us, the Jacobian's "
        f"{r['jacobian_alone_us']:.0f} us (least of five batches)")
    for q in r["kernels"]:
        if q["us_per_call"] >= 1.0:
            calls = ", ".join(f"{v} {k}" for k, v in sorted(q["calls"].items()))
            say(f"    {q['template']:24s} x{q['n']:<4d} {q['instructions']:5d} instructions, "
                f"{q['us_per_call']:6.1f} us; per instance {calls}")


def markdown_rows(runs):
    """The rows of docs/architecture.md section 5's table of whole runs (us per step, CPU
    time), one per run: generated from the committed JSON, test-checked
    (tests/docs/test_quoted_results.py)."""
    out = []
    for r in runs:
        u = r["us_per_step"]
        k = r.get("kernels_us_per_call")  # the run before this script timed the kernels
        kernels = f"{k:.0f}" if k is not None else "-"
        out.append(
            f"| {r['case']}, {r['brake']} | {r['nx']:,} | {r['steps']:,} | "
            f"{r['nre'] / r['steps']:.2f} / {r['nni'] / r['steps']:.2f} / "
            f"{r['nsetups'] / r['steps']:.3f} | {r['netf']:,} / {r['ncfn']:,} | "
            f"{r['residual_us_each']:.0f} ({kernels}) | "
            f"{r['jacobian_us_each']:.0f} | {r['lu_factor_us_each']:.0f} / "
            f"{r['lu_solve_us_each']:.0f} | {u['residual']:.0f} / {u['jacobian']:.0f} / "
            f"{u['lu_factor']:.0f} / {u['lu_solve']:.0f} / {u['idas_rest']:.0f} | "
            f"{u['total']:.0f} | {r['cpu_s']:.2f} |")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--wagons", type=int, default=None)
    ap.add_argument("--cases", default="full-service,emergency")
    ap.add_argument("--brakes", default="calibrated,pneumatic")
    ap.add_argument("--at", type=float, default=10.0,
                    help="s: the state at which the Newton matrix is taken")
    ap.add_argument("--out", default="benchmarks/results/bench_pneumatic_profile")
    a = ap.parse_args()
    say(f"bench_pneumatic_profile ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{os.cpu_count()} cores, shared; load {os.getloadavg()[0]:.2f} at the start); CPU "
        "time of this process")
    rows = []
    for case in a.cases.split(","):
        for brake in a.brakes.split(","):
            rows.append(profile(case, brake, a.wagons, a.at))
            show(rows[-1])
    for case in a.cases.split(","):
        by = {r["brake"]: r for r in rows if r["case"] == case}
        if {"calibrated", "pneumatic"} <= set(by):
            c, p = by["calibrated"], by["pneumatic"]
            say(f"{case}: pneumatic / calibrated CPU {p['cpu_s'] / c['cpu_s']:.2f}x, steps "
                f"{p['steps'] / c['steps']:.2f}x, per step "
                f"{p['us_per_step']['total'] / c['us_per_step']['total']:.2f}x")
    Path(a.out + ".txt").write_text("\n".join(lines) + "\n")
    Path(a.out + ".json").write_text(json.dumps({"runs": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
