"""Issue 22: where the emergency's extra ~2,000 IDAS steps go in the runs that take them.

    PYTHONPATH=. python benchmarks/pipe_ringing.py [--out PATH]

The 212-vehicle emergency stop (pneumatic brake, the study's 10 ms grid and
``rigs.TOLERANCES``) takes either about 15,500 or about 17,600 steps, the mode flipped by
rounding (benchmarks/bench_state_order.py: the initial speed in its seventh digit, or the
states' order).  This runs one of each: the study's run in flatten's order (the state
order's window 1) and in the LU order (the default), which fall into the two modes, and
compares their outputs from :data:`SPAN`: for each state the standard deviation over the
span, relative to the larger run's range of that state; the states that move most in
the one run and not in the other, and per vehicle the brake pipe's first-cell flow.
Writes ``--out``.txt and .json (default benchmarks/results/pipe_ringing).
"""

import argparse
import json
import os
import re
import time
from pathlib import Path

import numpy as np
from ltdmodel.studies import emergency_braking, rigs

import ltdmodel as ltd
from ltdmodel.compiler import ordering

SPAN = (26.0, 34.0)  # s: inside the stretch where the modes' step counts part
T_END = emergency_braking.T_END
lines = []


def say(text):
    print(text, flush=True)
    lines.append(text)


def run(window):
    default, ordering.WINDOW = ordering.WINDOW, window
    try:
        model = ltd.compile(emergency_braking.build("wedge", None, brake="pneumatic"))
    finally:
        ordering.WINDOW = default
    t = np.linspace(0.0, T_END, int(round(T_END / rigs.DT)) + 1)
    res = ltd.simulate(model, t, progress=False, **rigs.TOLERANCES)
    names = sorted(model.state_names)
    return res, names, np.vstack([res[n] for n in names])


def doc_fragments(d):
    """The phrases docs/architecture.md quotes from the committed JSON ``d``
    (tests/docs/test_quoted_results.py checks each is there)."""
    quiet, ringing = (d["runs"][k] for k in ("flatten's order", "LU order"))
    top = sorted(ringing["pipe_flow_std_kg_per_s"].items(), key=lambda kv: -kv[1])[:8]
    vehicles = sorted(int(k) for k, _ in top)
    w = ringing["most_flow"]
    return [f"{quiet['steps']:,} and {ringing['steps']:,} steps",
            f"vehicles {vehicles[0]}-{vehicles[-1]}",
            f"{top[-1][1]:.1e}-{top[0][1]:.1e} kg/s against a median of "
            f"{ringing['pipe_flow_std_median_kg_per_s']:.1e} over the train "
            f"({quiet['pipe_flow_std_median_kg_per_s']:.1e} in the other run)",
            f"{w['p1']['std_Pa']:.0f} Pa about {w['p1']['mean_Pa'] / 1e3:.1f} kPa",
            f"{w['p2']['std_Pa']:.1f} Pa"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="benchmarks/results/pipe_ringing")
    a = ap.parse_args()
    say(f"pipe_ringing ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load "
        f"{os.getloadavg()[0]:.2f}): the emergency in flatten's order and in the LU order, "
        f"outputs from {SPAN[0]:g} to {SPAN[1]:g} s")
    runs = {label: run(w) for label, w in (("flatten's order", 1),
                                          ("LU order", ordering.WINDOW))}
    names = next(iter(runs.values()))[1]
    t = next(iter(runs.values()))[0].t
    span = (t >= SPAN[0]) & (t <= SPAN[1])
    scale = np.maximum(*[np.ptp(X, axis=1) for _, _, X in runs.values()])
    scale = np.where(scale > 0, scale, 1.0)
    out = {"span_s": SPAN, "runs": {}}
    for label, (res, _, X) in runs.items():
        rel = X[:, span].std(axis=1) / scale
        top = np.argsort(rel)[::-1][:10]
        flow = {int(m.group(1)): float(X[i, span].std()) for i, n in enumerate(names)
                if (m := re.fullmatch(r"bp(\d+)\.m_flow1", n))}
        worst = sorted(flow, key=flow.get, reverse=True)[:8]
        out["runs"][label] = {
            "steps": res.stats["nsteps"],
            "top_states": [{"state": names[i], "std_over_range": float(rel[i])} for i in top],
            "pipe_flow_std_kg_per_s": flow,
            "pipe_flow_std_median_kg_per_s": float(np.median(list(flow.values())))}
        say(f"{label}: {res.stats['nsteps']:,} steps; the states that move most "
            f"(std / range): " + ", ".join(f"{names[i]} {rel[i]:.1e}" for i in top[:6]))
        say("  brake pipe m_flow1 std (kg/s), the largest: " + ", ".join(
            f"vehicle {k} {flow[k]:.1e}" for k in worst) + f"; median over the vehicles "
            f"{out['runs'][label]['pipe_flow_std_median_kg_per_s']:.1e}")
        out["runs"][label]["most_flow"] = {"vehicle": worst[0]}
        for n in ("p1", "p2"):
            k = worst[0]
            i = names.index(f"bp{k}.{n}")
            out["runs"][label]["most_flow"][n] = {"mean_Pa": float(X[i, span].mean()),
                                                  "std_Pa": float(X[i, span].std())}
            say(f"  bp{k}.{n}: mean {X[i, span].mean():.1f} Pa, std {X[i, span].std():.2f} Pa")
    Path(a.out + ".txt").write_text("\n".join(lines) + "\n")
    Path(a.out + ".json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
