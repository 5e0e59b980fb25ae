"""Issue 26's target: the sensitivities of the largest buff force w.r.t. six parameters
by the adjoint and the forward method agree within 3 %, and the central-difference check
of the true maximum (plain runs at p (1 +- h), the equilibrium start recomputed, h from
1 % shrunk to at least 0.01 % until the maximiser is the same on both sides and the
one-sided differences agree: components/train/sensitivity.py) within 10 %, for every
parameter; on two consists:

* ``dp_2p40p1``: the sample distributed-power consist (studies/consists/dp_2p40p1.toml),
  its first ``--t-end`` s (default 60);
* ``dp_2p100p1p100``: the 2+100+1+100 train of studies/consists/dp_2p100p1p100.toml on
  its graded route, with its schedule replaced by a short one that keeps the two service
  applications (:data:`DP_SCHEDULE`: off power at 1 s, a 50 kPa service application at
  3 s, release at 18 s, a second at 25 s; 32 s in all, the largest buff force at 28.9 s)
  so that the sensitivity runs of 204 vehicles stay short on the shared machine.

The max_buff sensitivities are those of the true maximum (Danskin's theorem, the default
of ``ltd sensitivity``); the smooth maximum's value is reported beside it.  An accuracy
benchmark (no timing target); output in benchmarks/results/bench_own_sensitivity.json
(both consists)
and bench_own_sensitivity_{NAME}.txt.

    PYTHONPATH=. python benchmarks/bench_own_sensitivity.py [--consist NAME ...] [--write-docs]
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from ltdmodel.components.train.run import consist_train
from ltdmodel.components.train.sensitivity import sensitivity

CONSISTS = Path(__file__).resolve().parent.parent / "studies" / "consists"
RESULTS = Path(__file__).resolve().parent / "results"
#: the 2+100+1+100 train's short schedule: its two service applications within 40 s
DP_SCHEDULE = """
[[schedule]]
time_s = 1.0
effort = 0.0

[[schedule]]
time_s = 3.0
brake = "service"
reduction_kPa = 50.0

[[schedule]]
time_s = 18.0
brake = "release"

[[schedule]]
time_s = 25.0
brake = "service"
reduction_kPa = 50.0
"""
CASES = {
    "dp_2p40p1": {"t_end": 60.0,
                  "params": ["h1", "theta", "gap", "slave_lag", "ramp_rate",
                             "schedule[2].position"]},
    "dp_2p100p1p100": {"t_end": 32.0,
                       "params": ["h1", "theta", "gap", "slave_lag", "ramp_rate",
                                  "brake.commands[2].time"]},
}


def short_dp_consist(folder):
    """dp_2p100p1p100.toml with :data:`DP_SCHEDULE` instead of its own schedule (its
    route and catalogue by absolute path)."""
    text = (CONSISTS / "dp_2p100p1p100.toml").read_text()
    head = text[:text.index("[[schedule]]")]
    head = head.replace('catalogue = "user_catalogue"',
                        f'catalogue = "{CONSISTS / "user_catalogue"}"')
    head = head.replace('route = "dp_2p100p1p100_route.toml"',
                        f'route = "{CONSISTS / "dp_2p100p1p100_route.toml"}"')
    path = Path(folder) / "dp_2p100p1p100_short.toml"
    path.write_text(head + DP_SCHEDULE)
    return path


def run_case(name, folder):
    case = CASES[name]
    path = short_dp_consist(folder) if name == "dp_2p100p1p100" else CONSISTS / f"{name}.toml"
    train = consist_train(path)
    runs = {}
    for m in ("forward", "adjoint"):
        tb = time.perf_counter()
        runs[m] = sensitivity(train, ["max_buff"], case["params"], t_end=case["t_end"],
                              method=m, check=len(case["params"]) if m == "adjoint" else 0)
        runs[m]["wall_s"] = time.perf_counter() - tb  # the adjoint's with the check
    fwd, adj = (runs[m]["sensitivities"]["max_buff"] for m in ("forward", "adjoint"))
    check = runs["adjoint"]["finite_difference_check"]["max_buff"]
    a = runs["adjoint"]
    peak = a["peaks"]["max_buff"]
    second = peak["second_peak"]
    lines = [f"{name}: d ln y / d ln p of the true max_buff over {case['t_end']:g} s "
             f"(true maximum {a['outputs']['max_buff'] / 1e3:.1f} kN at "
             f"{peak['time_s']:.3f} s on cpl{peak['coupling']}, KS "
             f"{a['smooth_maximum']['max_buff'] / 1e3:.1f} kN; second peak "
             + (f"{second['value'] / 1e3:.1f} kN on cpl{second['coupling']} at "
                f"{second['time_s']:.3f} s, {100 * second['relative_gap']:.2f} % below"
                if second else "none")
             + f", one-sided: {peak['one_sided']}); adjoint {a['stats']}, forward "
             f"{runs['forward']['stats']}",
             f"{'parameter':24s}{'adjoint':>11s}{'forward':>11s}{'adj/fwd':>10s}"
             f"{'c.d.':>11s}{'step':>9s}{'vs cd':>9s}  maximiser changed"]
    ok = True
    for n in fwd:
        rel = _apart(adj[n], fwd[n])
        c = check[n]
        ok = ok and rel <= 0.03 and c["relative_difference"] <= 0.10
        lines.append(f"{n:24s}{adj[n]:11.4g}{fwd[n]:11.4g}{100 * rel:9.2f}%"
                     f"{c['central_difference']:11.4g}{100 * c['step']:8.2g}%"
                     f"{100 * c['relative_difference']:8.1f}%  {c['maximiser_changed']}")
    lines.append(f"target (adjoint/forward within 3 %, central differences within 10 %, "
                 f"every parameter): {'met' if ok else 'NOT met'}")
    lines += [f"warning: {w}" for w in a["warnings"]]
    return lines, {"t_end_s": case["t_end"], "forward": runs["forward"],
                   "adjoint": a, "target_met": ok}


def finite(value):
    """JSON without NaN or Infinity: None in their place."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


DOC_BEGIN = ("<!-- bench_own_sensitivity:begin (generated: benchmarks/bench_own_sensitivity.py"
             " --write-docs) -->")
DOC_END = "<!-- bench_own_sensitivity:end -->"
DOCS = Path(__file__).resolve().parent.parent / "docs" / "optimisation.md"


def _pct(x):
    if x is None:
        return "-"
    return f"{100 * x:.2f} %" if 100 * x < 1 else f"{100 * x:.1f} %"


def _apart(x, ref):
    """|x - ref| / |ref| (0 where both are 0: a parameter without effect)."""
    if ref == 0:
        return 0.0 if abs(x) < 1e-9 else float("inf")
    return abs(x - ref) / abs(ref)


def docs_table(results):
    """The markdown of docs/optimisation.md's block, from the benchmark's JSON."""
    out = []
    for name, r in results.items():
        a, f = r["adjoint"], r["forward"]
        peak = a["peaks"]["max_buff"]
        second = peak["second_peak"]
        tol = (f" at reltol {a['stats']['maximum_reltol']:g}" if "maximum_reltol" in a["stats"]
               else "")
        out.append(
            f"**{name}**, {r['t_end_s']:g} s: true maximum "
            f"{a['outputs']['max_buff'] / 1e3:,.1f} kN at {peak['time_s']:.2f} s on "
            f"cpl{peak['coupling']} (KS {a['smooth_maximum']['max_buff'] / 1e3:,.1f} kN); "
            + (f"second peak {second['value'] / 1e3:,.1f} kN on cpl{second['coupling']} at "
               f"{second['time_s']:.2f} s, {100 * second['relative_gap']:.2f} % below"
               if second else "no second peak")
            + f" ({'one-sided' if peak['one_sided'] else 'not one-sided'}); IDAS steps"
            f"{tol}: adjoint {a['stats']['nsteps']:,} forward + "
            f"{a['stats']['nstepsB']:,} backward, forward {f['stats']['nsteps']:,}; target "
            f"{'met' if r['target_met'] else 'not met'}.")
        out.append("")
        out += ["| d ln F / d ln p | adjoint | forward | apart | c.d. | step | apart | "
                "maximiser changed |", "|---|---|---|---|---|---|---|---|"]
        fa, ff = a["sensitivities"]["max_buff"], f["sensitivities"]["max_buff"]
        check = a["finite_difference_check"]["max_buff"]
        for n in fa:
            c = check[n]
            out.append(f"| {n} | {fa[n]:.4g} | {ff[n]:.4g} | {_pct(_apart(fa[n], ff[n]))} "
                       f"| {c['central_difference']:.4g} | {100 * c['step']:g} % | "
                       f"{_pct(c['relative_difference'])} | "
                       f"{'yes' if c['maximiser_changed'] else 'no'} |")
        worst = (max(_apart(fa[n], ff[n]) for n in fa),
                 max(check[n]["relative_difference"] for n in fa))
        out += [f"\nLargest differences: adjoint to forward {_pct(worst[0])}, adjoint to "
                f"central differences {_pct(worst[1])}.", ""]
    return "\n".join(out).strip() + "\n"


def write_docs(results):
    doc = DOCS.read_text()
    i, j = doc.index(DOC_BEGIN) + len(DOC_BEGIN), doc.index(DOC_END)
    DOCS.write_text(doc[:i] + "\n" + docs_table(results) + doc[j:])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--consist", action="append", choices=list(CASES))
    ap.add_argument("--write-docs", action="store_true",
                    help="only regenerate docs/optimisation.md's block from the saved JSON")
    ap.add_argument("--json", type=Path, default=RESULTS / "bench_own_sensitivity.json",
                    help="the results file (each consist's entry replaced by this run's)")
    args = ap.parse_args()
    names = args.consist or list(CASES)
    RESULTS.mkdir(exist_ok=True)
    path = args.json
    if args.write_docs:
        return write_docs(json.loads(path.read_text()))
    results = json.loads(path.read_text()) if path.exists() else {}
    results = {k: v for k, v in results.items() if k in CASES}  # each consist's latest
    with tempfile.TemporaryDirectory() as folder:
        for name in names:
            lines, results[name] = run_case(name, folder)
            print("\n".join(lines), flush=True)
            (RESULTS / f"bench_own_sensitivity_{name}.txt").write_text("\n".join(lines) + "\n")
            path.write_text(json.dumps(finite(results), indent=2) + "\n")


if __name__ == "__main__":
    main()
