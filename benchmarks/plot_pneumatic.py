"""The pneumatic brake on the paper's 1+1 train (212 vehicles, wedge gears) beside the
calibrated brake: the 170 kPa full-service stop and the emergency stop, each run once per
brake model.  Writes

* docs/results/pneumatic_brake.json: per case and brake model the Table 3 quantities, the
  brake-timing keys (``pipe_drop_time_s``, ``cylinder_half_time_s``), the emergency wave
  speed fitted to ``pipe_drop_time_s`` and the integration cost;
* docs/figures/pneumatic_{full_service,emergency}.png: the pipe pressure along the train
  against time (heat map, pneumatic) and the cylinder pressures at the head, middle and tail
  wagons, pneumatic beside calibrated;
* benchmarks/results/bench_pneumatic.{txt,json} from the same runs (integration wall time,
  steps, ratio to the calibrated brake and to real time, load average).

``--write-docs`` writes docs/validation.md's table from the JSON (no run).  Run from the
repository root: ``PYTHONPATH=. python benchmarks/plot_pneumatic.py``
(``--cases full-service`` for one; ``--wagons N`` for a smaller train, then nothing is
written under docs/; ``--pipe-thermal LAW`` runs the pneumatic brake's pipe with another
thermal law than the default, components.brakes.pneumatic.system.PIPE_THERMAL, and writes
docs/results/pneumatic_brake_LAW.json and benchmarks/results/bench_pneumatic_LAW.* only;
with ``--pipe-thermal polytropic --polytropic-exponent 1.4``, the adiabatic gas,
pneumatic_brake_adiabatic.json).
"""

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from ltdmodel.components.brakes.pneumatic.system import PIPE_THERMAL
from ltdmodel.components.train.brake_commands import BrakeCommand
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.studies.rigs import T_END, analyse, build_train, run_braking

#: s: the emergency study's tail-device lag and run length (studies/emergency_braking.py)
TAIL_LAG, T_EMERGENCY = 3.5, 80.0
CASES = ("full-service", "emergency")


def build(case, brake, wagons, thermal=None, exponent=None):
    kw = {"pipe_thermal": thermal} if brake == "pneumatic" and thermal else {}
    gas = {"pipe_polytropic_exponent": exponent} if brake == "pneumatic" and exponent else {}
    if case == "full-service":
        return build_train("wedge", wagons, brake=brake, params=gas, **kw), T_END
    return build_train("wedge", wagons, params={"tail_lag": TAIL_LAG, **gas},
                       brake_commands=[BrakeCommand(0.0, "emergency")], brake=brake,
                       **kw), T_EMERGENCY


def wave_speed(train, drop, before):
    """m/s: the slope of position over pipe_drop_time_s for the wagons the head's wave
    reaches before ``before`` s (the remote's and the tail's lags): a least-squares line."""
    x = np.array([train.offsets[int(b.name[3:]) - 1] for b in train.brakes])
    t = np.array([np.nan if d is None else d for d in drop])
    use = np.isfinite(t) & (t < before)
    if use.sum() < 3:
        return None
    return float(np.polyfit(t[use], x[use], 1)[0])


def run(case, brake, wagons, thermal=None, exponent=None):
    train, t_end = build(case, brake, wagons, thermal, exponent)
    load0 = os.getloadavg()[0]
    model, res, compile_s = run_braking(train, t_end=t_end, dt=0.05)
    a = analyse(train, res, t_cmd=0.0)
    keys = brake_timing(train, res)
    lag = res.param("slave_lag") if "slave_lag" in res.model.parameter_names else 1e9
    out = {"case": case, "brake": brake, "n_vehicles": train.n_vehicles,
           "pipe_thermal": train.pneumatic.thermal if train.pneumatic else None,
           "braking_distance_m": a["braking_distance_m"], "braking_time_s": a["braking_time_s"],
           "max_coupler_force_kN": a["max_coupler_force_kN"],
           "max_force_vehicle": a["max_force_vehicle"], "max_force_wagon": a["max_force_wagon"],
           **keys, "wave_speed_m_per_s": wave_speed(train, keys["pipe_drop_time_s"], lag),
           "cylinder_max_kPa": [float(res[f"{b.name}.p"].max() / 1e3) for b in train.brakes],
           "integration_s": res.wall_time, "solver_steps": int(res.stats.get("nsteps", 0)),
           "compile_s": compile_s, "simulated_s": t_end,
           "load_before": load0, "load_after": os.getloadavg()[0]}
    return out, train, res


def figure(case, runs, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (_pn, tr_pn, res_pn), (_cal, tr_cal, res_cal) = runs["pneumatic"], runs["calibrated"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.5))
    names = [f"{b.name}.pipe" for b in tr_pn.brakes]
    P = np.array([res_pn[n] for n in names]) / 1e3
    x = np.array([tr_pn.offsets[int(b.name[3:]) - 1] for b in tr_pn.brakes])
    upto = res_pn.t <= 40.0
    im = ax1.pcolormesh(res_pn.t[upto], x, P[:, upto], shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax1, label="brake-pipe pressure (kPa, gauge)")
    ax1.set_xlabel("time since the brake command (s)")
    ax1.set_ylabel("position from the head (m)")
    ax1.set_title(f"pneumatic brake: pipe pressure, {case}")
    n = len(tr_pn.brakes)
    for i, ls in ((0, "-"), (n // 2, "--"), (n - 1, ":")):
        b = tr_pn.brakes[i]
        ax2.plot(res_pn.t, res_pn[f"{b.name}.p"] / 1e3, "C0", ls=ls,
                 label=f"pneumatic, {b.name}")
        c = tr_cal.brakes[i]
        ax2.plot(res_cal.t, res_cal[f"{c.name}.p"] / 1e3, "C1", ls=ls,
                 label=f"calibrated, {c.name}")
    ax2.set_xlim(0, 60)
    ax2.set_xlabel("time since the brake command (s)")
    ax2.set_ylabel("brake-cylinder pressure (kPa, gauge)")
    ax2.legend(fontsize=8)
    ax2.grid(True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def bench(rows, out):
    lines = [f"bench_pneumatic ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
             f"{os.cpu_count()} cores shared by other sessions; benchmarks/plot_pneumatic.py)",
             f"{'case':13s} {'brake':10s} {'veh':>4s} {'steps':>7s} {'integr. s':>9s} "
             f"{'x real':>7s} {'load':>9s}"]
    summary = []
    for r in rows:
        lines.append(f"{r['case']:13s} {r['brake']:10s} {r['n_vehicles']:4d} "
                     f"{r['solver_steps']:7d} {r['integration_s']:9.1f} "
                     f"{r['simulated_s'] / r['integration_s']:7.2f} "
                     f"{r['load_before']:4.1f}/{r['load_after']:4.1f}")
    for case in {r["case"] for r in rows}:
        cal = next(r for r in rows if r["case"] == case and r["brake"] == "calibrated")
        pn = next(r for r in rows if r["case"] == case and r["brake"] == "pneumatic")
        ratio = pn["integration_s"] / cal["integration_s"]
        real = pn["simulated_s"] / pn["integration_s"]
        summary.append({"case": case, "ratio_to_calibrated": ratio, "real_time_factor": real,
                        "ratio_target_met": ratio <= 3.0, "real_time_target_met": real >= 10.0})
        lines.append(f"{case}: pneumatic / calibrated integration {ratio:.2f}x (target <= 3x: "
                     f"{'met' if ratio <= 3 else 'NOT met'}); {real:.2f}x faster than real "
                     f"time (target >= 10x: {'met' if real >= 10 else 'NOT met'})")
    Path(out + ".txt").write_text("\n".join(lines) + "\n")
    Path(out + ".json").write_text(json.dumps({"runs": rows, "summary": summary}, indent=2)
                                   + "\n")
    print("\n".join(lines))


def _spread(values):
    v = [x for x in values if x is not None]
    return max(v) - min(v) if v else float("nan")


def _fmt(x, f="{:.0f}"):
    return "-" if x is None else f.format(x)


def docs_table(results):
    """The validation table (markdown) from docs/results/pneumatic_brake.json."""
    from ltdmodel.studies.full_braking import PAPER

    exp = PAPER["experiment"]
    rows = ["| quantity | experiment (Table 3) | calibrated brake | pneumatic brake |",
            "|---|---|---|---|"]
    fs = results.get("full-service", {})
    em = results.get("emergency", {})
    cal, pn = fs.get("calibrated", {}), fs.get("pneumatic", {})
    for label, key, f in (("full service: braking distance (m)", "braking_distance_m", "{:.0f}"),
                          ("full service: braking time (s)", "braking_time_s", "{:.1f}"),
                          ("full service: max coupler force (kN)", "max_coupler_force_kN",
                           "{:.0f}"),
                          ("full service: wagon with the max force", "max_force_wagon", "{}")):
        rows.append(f"| {label} | {_fmt(exp[key], f)} | {_fmt(cal.get(key), f)} | "
                    f"{_fmt(pn.get(key), f)} |")
    for label, run, fn in (
            ("full service: 10 kPa drop at the first / last wagon (s)", fs,
             lambda r: f"{r['pipe_drop_time_s'][0]:.2f} / {r['pipe_drop_time_s'][-1]:.2f}"),
            ("full service: head-to-tail spread of cylinder_half_time_s (s)", fs,
             lambda r: f"{_spread(r['cylinder_half_time_s']):.1f}"),
            ("full service: largest cylinder pressure, first / last wagon (kPa)", fs,
             lambda r: f"{r['cylinder_max_kPa'][0]:.0f} / {r['cylinder_max_kPa'][-1]:.0f}"),
            ("emergency: wave speed from pipe_drop_time_s (m/s)", em,
             lambda r: _fmt(r["wave_speed_m_per_s"])),
            ("emergency: largest cylinder pressure, first / last wagon (kPa)", em,
             lambda r: f"{r['cylinder_max_kPa'][0]:.0f} / {r['cylinder_max_kPa'][-1]:.0f}"),
            ("emergency: braking distance (m)", em, lambda r: f"{r['braking_distance_m']:.0f}"),
            ("emergency: max coupler force (kN)", em,
             lambda r: f"{r['max_coupler_force_kN']:.0f}")):
        cells = [fn(run[b]) if b in run else "-" for b in ("calibrated", "pneumatic")]
        rows.append(f"| {label} | - | {cells[0]} | {cells[1]} |")
    return "\n".join(rows)


def lookup_table(calibrated, pneumatic):
    """Table 3 with the lookup gears: the study's JSON of both brake models
    (docs/results/full_braking_lookup.json, full_braking_lookup_pneumatic.json)."""
    from ltdmodel.studies.full_braking import PAPER

    exp = PAPER["experiment"]
    rows = ["| lookup gears | experiment (Table 3) | calibrated brake | pneumatic brake |",
            "|---|---|---|---|"]
    for label, key, f in (("braking distance (m)", "braking_distance_m", "{:.0f}"),
                          ("braking time (s)", "braking_time_s", "{:.1f}"),
                          ("max coupler force (kN)", "max_coupler_force_kN", "{:.0f}"),
                          ("wagon with the max force", "max_force_wagon", "{}")):
        rows.append(f"| {label} | {_fmt(exp[key], f)} | {_fmt(calibrated[key], f)} | "
                    f"{_fmt(pneumatic[key], f)} |")
    return "\n".join(rows)


def tables(root=Path(".")):
    """Both generated tables of docs/validation.md, from the committed JSON."""
    res = root / "docs" / "results"
    results = json.loads((res / "pneumatic_brake.json").read_text())
    text = docs_table(results)
    lookup = res / "full_braking_lookup_pneumatic.json"
    if lookup.exists():
        text += "\n\n" + lookup_table(json.loads((res / "full_braking_lookup.json").read_text()),
                                       json.loads(lookup.read_text()))
    return text


def write_docs():
    doc = Path("docs/validation.md")
    text = doc.read_text()
    begin = "<!-- pneumatic_brake:begin (generated: plot_pneumatic.py --write-docs) -->\n"
    end = "<!-- pneumatic_brake:end -->"
    head, rest = text.split(begin)
    _, tail = rest.split(end)
    doc.write_text(head + begin + tables() + "\n" + end + tail)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    p.add_argument("--wagons", type=int, default=None)
    p.add_argument("--write-docs", action="store_true",
                   help="only write docs/validation.md's table from the committed JSON")
    p.add_argument("--pipe-thermal", default=PIPE_THERMAL,
                   help=f"the pneumatic pipe's thermal law (default {PIPE_THERMAL})")
    p.add_argument("--polytropic-exponent", type=float, default=None,
                   help="with --pipe-thermal polytropic: the pipe gas's exponent (the "
                        "catalogue's pipe_polytropic_exponent by default; 1.4, the adiabatic "
                        "gas, writes pneumatic_brake_adiabatic.json)")
    a = p.parse_args()
    if a.write_docs:
        write_docs()
        return
    docs = a.wagons is None
    other = "" if a.pipe_thermal == PIPE_THERMAL else "_" + a.pipe_thermal.replace("-", "_")
    if a.polytropic_exponent is not None:
        if a.pipe_thermal != "polytropic":
            p.error("--polytropic-exponent needs --pipe-thermal polytropic")
        if a.polytropic_exponent != 1.0:
            other = "_adiabatic" if a.polytropic_exponent == 1.4 else \
                f"_polytropic_{a.polytropic_exponent:g}"
    results, rows = {}, []
    done = Path(f"docs/results/pneumatic_brake{other}.json")
    if docs and done.exists():  # the cases not run now are kept
        results = {c: r for c, r in json.loads(done.read_text()).items() if c not in a.cases}
        bench_json = Path(f"benchmarks/results/pneumatic_validation_runs{other}.json")
        if bench_json.exists():
            rows = [r for r in json.loads(bench_json.read_text())["runs"]
                    if r["case"] not in a.cases]
    for case in a.cases:
        runs = {}
        for brake in ("calibrated", "pneumatic"):
            out, train, res = run(case, brake, a.wagons, a.pipe_thermal,
                                  a.polytropic_exponent)
            print(f"{case} {brake}: {out['braking_distance_m']:.0f} m, "
                  f"{out['max_coupler_force_kN']:.0f} kN, {out['solver_steps']} steps, "
                  f"{out['integration_s']:.1f} s, wave {out['wave_speed_m_per_s']}", flush=True)
            runs[brake] = (out, train, res)
            rows.append({k: v for k, v in out.items() if not isinstance(v, list)})
            results.setdefault(case, {})[brake] = out
        if docs and not other:
            figure(case, runs, f"docs/figures/pneumatic_{case.replace('-', '_')}.png")
    if docs:
        done.write_text(json.dumps(results, indent=2) + "\n")
    # the validation runs' table (bench_pneumatic.py writes bench_pneumatic.*, the targets)
    bench(rows, f"benchmarks/results/pneumatic_validation_runs{other}" if docs
          else "/tmp/pneumatic_validation_runs")


if __name__ == "__main__":
    main()
