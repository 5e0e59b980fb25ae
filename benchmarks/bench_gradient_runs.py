"""What a run with gradients costs and how accurate it is, for the levers of issue 26's
``ltd optimise`` target (docs/optimisation.md, "The target on the sample consist"): the
consist of benchmarks/bench_optimise.py with 8 wagons instead of 40 (2 HXD1 + 8 C80 + 1
HXD1 remote, its route, two brake commands), the largest buff force of 195-250 s as its
smooth maximum (sharpness 200, scale and reference the plain run's true maximum) and the
distance, w.r.t. the two command times and the remote's lag at (195 s, 210 s, 0.5 s).
Each variant: process CPU time over a plain run's (reltol 1e-6 / abstol 1e-8, the best of
three), IDAS steps, the gradient; against central differences (+-0.01 s) of forward runs
at reltol 1e-8.  Output in benchmarks/results/bench_gradient_runs.{txt,json}.

    PYTHONPATH=. python benchmarks/bench_gradient_runs.py
"""

import json
import tempfile
import time
from pathlib import Path

import numpy as np
from ltdmodel.components.train.optimise import UNCHECKED_ABSTOL, gradient_spec
from ltdmodel.components.train.sensitivity import TOLERANCES, output_specs

import ltdmodel as ltd
from benchmarks.bench_optimise import consist
from ltdmodel.cli import registry
from ltdmodel.solvers.sensitivity import sensitivities

RESULTS = Path(__file__).resolve().parent / "results"
NAMES = ["brake_t1", "brake_t2", "slave_lag"]
OUTPUTS = ["max_buff@195:250", "distance"]
X = {"brake_t1": 195.0, "brake_t2": 210.0, "slave_lag": 0.5}
T_END, DT, STEP = 250.0, 0.05, 0.01
WAGONS = 8
#: (label, method, IDAS options over TOLERANCES, only the values are used)
VARIANTS = [
    ("forward, reltol 1e-4", "forward", {"reltol": 1e-4, "abstol": 1e-6}),
    ("forward, reltol 1e-4, fsens_err_con false", "forward",
     {"reltol": 1e-4, "abstol": 1e-6, "fsens_err_con": False}),
    ("forward, reltol 1e-4, staggered", "forward",
     {"reltol": 1e-4, "abstol": 1e-6, "sensitivity_method": "staggered"}),
    ("adjoint, reltol 1e-4", "adjoint", {"reltol": 1e-4, "abstol": 1e-6}),
    ("forward, reltol 1e-5", "forward", {"reltol": 1e-5, "abstol": 1e-7}),
    ("forward, reltol 1e-6", "forward", {}),
    ("forward, reltol 1e-6, directions' abstol 1e-4", "forward", {"fsens_abstol": 1e-4}),
    ("forward, reltol 1e-6, directions unchecked", "forward",
     {"fsens_abstol": UNCHECKED_ABSTOL}),
]


def small_consist(folder):
    path = consist(folder)
    text = path.read_text(encoding="utf-8")
    assert 'type = "C80"\ncount = 40' in text
    path.write_text(text.replace('type = "C80"\ncount = 40',
                                 f'type = "C80"\ncount = {WAGONS}'), encoding="utf-8")
    return path


def main():
    with tempfile.TemporaryDirectory() as folder:
        train = registry.consist_runner().consist_train(small_consist(folder), route=None,
                                                        catalogue=None, start=None)
    model = ltd.compile(train)
    t = np.linspace(0.0, T_END, int(round(T_END / DT)) + 1)
    start = train.equilibrium_start
    cpu = []
    for _ in range(4):  # the first builds the integrator
        c0 = time.process_time()
        res = ltd.simulate(model, t, params=X, initial=start(X), progress=False,
                           **TOLERANCES)
        cpu.append(time.process_time() - c0)
    plain = min(cpu[1:])
    specs = [gradient_spec(o, res, 200.0)
             for o in output_specs(train, model, OUTPUTS, T_END)]

    def run(method, options, values=X, names=NAMES):
        return sensitivities(model, t[[0, -1]], specs, names, values=values, initial=start,
                             method=method, **{**TOLERANCES, **options})

    fd = np.zeros((len(OUTPUTS), len(NAMES)))
    for j, n in enumerate(NAMES):
        up, down = dict(X), dict(X)
        up[n] += STEP
        down[n] -= STEP
        tight = {"reltol": 1e-8, "abstol": 1e-10}
        fd[:, j] = (run("forward", tight, up).values
                    - run("forward", tight, down).values) / (2 * STEP)
    out = {"consist": f"bench_optimise's consist with {WAGONS} wagons", "point": X,
           "outputs": OUTPUTS, "parameters": NAMES, "plain_run_cpu_s": plain,
           "plain_run_steps": int(res.stats["nsteps"]), "central_differences": fd.tolist(),
           "variants": []}
    value_variants = [("value run, reltol 1e-4 (one direction unchecked)", "forward",
                       {"reltol": 1e-4, "abstol": 1e-6, "fsens_abstol": UNCHECKED_ABSTOL},
                       NAMES[:1]),
                      ("value run, reltol 1e-6 (one direction unchecked)", "forward",
                       {"fsens_abstol": UNCHECKED_ABSTOL}, NAMES[:1])]
    for label, method, options, *names in [v + (NAMES,) for v in VARIANTS] + value_variants:
        run(method, options, names=names[0])  # builds
        c0 = time.process_time()
        s = run(method, options, names=names[0])
        c = time.process_time() - c0
        entry = {"variant": label, "cost": c / plain, "steps": int(s.stats["nsteps"]),
                 "backward_steps": int(s.stats.get("nstepsB", 0)),
                 "values": s.values.tolist()}
        if names[0] == NAMES:
            entry["jacobian"] = s.jacobian.tolist()
            entry["slave_lag_vs_cd"] = [float(s.jacobian[i, 2] / fd[i, 2])
                                        for i in range(len(OUTPUTS))]
        out["variants"].append(entry)
        print(label, f"{entry['cost']:.2f}", entry["steps"], flush=True)
    lines = [f"bench_gradient_runs {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: "
             f"{out['consist']}, at {X}; plain run {plain:.2f} s CPU, "
             f"{out['plain_run_steps']:,} steps; central differences (+-{STEP} s, reltol "
             f"1e-8) of the buff KS w.r.t. the slave lag {fd[0, 2]:.1f} N/s, of the "
             f"distance {fd[1, 2]:.3f} m/s",
             "| run | plain-run equivalents | IDAS steps | d KS / d slave_lag (N/s) | "
             "its ratio to c.d. | d distance / d slave_lag | its ratio to c.d. |",
             "|---|---|---|---|---|---|---|"]
    for e in out["variants"]:
        if "jacobian" in e:
            J, r = e["jacobian"], e["slave_lag_vs_cd"]
            lines.append(f"| {e['variant']} | {e['cost']:.2f} | {e['steps']:,}"
                         + (f" + {e['backward_steps']:,} backward" if e["backward_steps"]
                            else "")
                         + f" | {J[0][2]:.1f} | {r[0]:.3f} | {J[1][2]:.3f} | {r[1]:.4f} |")
        else:
            lines.append(f"| {e['variant']} | {e['cost']:.2f} | {e['steps']:,} | | | | |")
    text = "\n".join(lines)
    print(text)
    (RESULTS / "bench_gradient_runs.txt").write_text(text + "\n", encoding="utf-8")
    (RESULTS / "bench_gradient_runs.json").write_text(json.dumps(out, indent=2) + "\n",
                                                      encoding="utf-8")


if __name__ == "__main__":
    main()
