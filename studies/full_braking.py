"""Full-service braking of the 1+1 heavy-haul train on level tangent track (paper §4.1).

170 kPa reduction from 79.6 km/h to a stop: Table 3 and Figure 10 of Lei et al. 2019.
The train is ``studies/consists/shuohuang_1p1.toml`` (HXD1 + 105 C80 + HXD1 + 105 C80
+ controllable tail device) with its calibrated brake settings (docs/validation.md);
``--wagons N`` puts N wagons behind the two locomotives (split evenly);
``--locomotives L`` with it spreads them behind L locomotives instead (distributed
power: the first is the master, the others slaves by radio, each ``slave_lag`` late),
e.g. ``--wagons 840 --locomotives 8`` is four 1+1 trains coupled.

Definitions (docs/validation.md):

* stopped: head speed below ``STOP_SPEED`` = 0.01 m/s (a smooth model never reaches 0);
  the stop time is interpolated on the 10 ms output grid; braking time and distance
  are counted from the brake command;
* maximum coupler force: the largest |force| of any coupling, buff or draft, up to the
  stop; ``max_force_vehicle`` is the 1-based position from the head of the vehicle
  whose REAR coupling carries it (all vehicles counted), ``max_force_wagon`` the
  wagon number among wagons only (the paper's numbering; null if that vehicle is a
  locomotive).
"""

import argparse
import time

import ltdmodel.studies
import numpy as np
from ltdmodel.components.draft_gears.friction_gear import TABLES
from ltdmodel.components.train.energy import energy_MJ
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.components.train.record import built
from ltdmodel.studies.rigs import (  # noqa: F401 - the former names of this module, re-exported
    DT,
    HEADLINE,
    STOP_SPEED,
    T_END,
    TOLERANCES,
    add_brake_model,
    add_gear_and_wagons,
    analyse,
    build_train,
    consist_path,
    proxy_wagons,
    run_braking,
    series,
    stop_time,
    timing_report,
)

import ltdmodel as ltd
from ltdmodel.cli.study import Study, integer, number, save_figure

PAPER = {  # Lei et al. 2019, Table 3
    "experiment": {"braking_distance_m": 1083, "braking_time_s": 72.4,
                   "max_coupler_force_kN": 1631, "max_force_wagon": 157},
    "lookup": {"braking_distance_m": 939, "braking_time_s": 79.6,
               "max_coupler_force_kN": 1482, "max_force_wagon": 147},
    "wedge": {"braking_distance_m": 922, "braking_time_s": 73.1,
              "max_coupler_force_kN": 1592, "max_force_wagon": 156},
}


def add_arguments(p):
    add_gear_and_wagons(p)
    add_brake_model(p)
    p.add_argument("--locomotives", type=integer(1), default=2,
                   help="with --wagons: locomotives the wagons are split behind (default 2; "
                        "distributed power, the first is the master)")
    p.add_argument("--speed-kmh", type=number(above=0), default=79.6, help="initial speed (km/h)")
    p.add_argument("--tables", choices=tuple(TABLES), default="softplus",
                   help="corner rounding of the gear tables: softplus (default, the validated "
                        "runs) or box (O(1) lookups; ~3x faster with LTDMODEL_CODEGEN=1)")


def study_train(args):
    """The train of the study's options (``ltd run full-braking`` and sweeps alike)."""
    return build_train(args.gear, args.wagons, args.speed_kmh,
                       locomotives=getattr(args, "locomotives", 2),
                       tables=getattr(args, "tables", "softplus"),
                       brake=getattr(args, "brake", "calibrated"))


def proxy_train(args):
    """A small train of the study's vehicles (rigs.proxy_wagons): its kernels are compiled
    ahead on a machine's first build (components.train.record.built)."""
    wagons = proxy_wagons(getattr(args, "locomotives", 2))
    return study_train(argparse.Namespace(**{**vars(args), "wagons": wagons}))


def study_inputs(args):
    """What the train of ``study_train(args)`` depends on besides the sources (the key of
    the whole-model cache, components.train.record.built)."""
    return ("full-braking", args.gear, args.wagons, args.speed_kmh,
            getattr(args, "locomotives", 2), getattr(args, "tables", "softplus"),
            getattr(args, "brake", "calibrated"))


def check(args):
    """The checks between the options (``Study.check``): an error message or None."""
    locomotives = getattr(args, "locomotives", 2)
    if locomotives != 2 and args.wagons is None:
        return "argument --locomotives: needs --wagons"
    if args.wagons is not None and args.wagons < locomotives:
        return (f"argument --wagons: must be >= --locomotives ({locomotives}, one wagon "
                f"behind each), got {args.wagons}")
    return None


def run(args):
    tb = time.perf_counter()
    message = check(args)  # also when run() is called without the command line
    if message:
        raise ltd.ModelError(message)
    # the train's record and compiled model, from the model cache on a warm run
    train, model, _ = built(study_inputs(args), lambda: study_train(args),
                            (ltdmodel.studies,), proxy=lambda: proxy_train(args))
    build = time.perf_counter() - tb
    model, res, compile_time = run_braking(train, model=model)
    a = analyse(train, res)
    out = {
        "gear": args.gear,
        "initial_speed_kmh": args.speed_kmh,
        **{k: a[k] for k in HEADLINE},
        "n_vehicles": train.n_vehicles,
        "energy_MJ": energy_MJ(res, upto=res.param("t_brake") + a["braking_time_s"]
                               if np.isfinite(a["braking_time_s"]) else None),
        "compile_time_s": build + compile_time,
        "wall_time_s": res.wall_time,
        "solver_steps": int(res.stats.get("nsteps", 0)),
        **brake_timing(train, res),
        "figures": [],
    }
    if not args.no_plots:
        out["figures"] = plots(args, train, res, a)
    return out


def plots(args, train, res, a):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    t_cmd = res.param("t_brake")
    ax1.plot(res.t - t_cmd, a["v"] * 3.6)
    ax1.set_xlabel("time since brake command (s)")
    ax1.set_ylabel("head speed (km/h)")
    ax2.plot(a["s"] - np.interp(t_cmd, res.t, a["s"]), a["v"] * 3.6)
    ax2.set_xlabel("distance (m)")
    for ax in (ax1, ax2):
        ax.grid(True)
        ax.set_ylim(bottom=0)
    fig.suptitle(f"170 kPa full-service braking, {args.gear} gears (paper Fig. 10a)")
    figs.append(save_figure(fig, args, f"full_braking_speed_{args.gear}.png"))

    fig, ax = plt.subplots(figsize=(10, 3.8))
    k = np.arange(1, len(a["profile_kN"]) + 1)
    ax.plot(k, a["profile_kN"], lw=1)
    for i, kind in enumerate(train.kinds[:-1]):
        if kind == "locomotive":
            ax.axvline(i + 1, color="grey", ls=":", lw=1)
    ax.plot(a["max_force_vehicle"], a["max_coupler_force_kN"], "ro")
    ax.set_xlabel("vehicle (from the head; coupling behind it)")
    ax.set_ylabel("largest |coupler force| (kN)")
    ax.set_title(f"largest coupler force along the train, {args.gear} gears (paper Fig. 10b)")
    ax.grid(True)
    figs.append(save_figure(fig, args, f"full_braking_forces_{args.gear}.png"))
    return figs


def report(r):
    gear = r["gear"]
    rows = [
        ("braking distance (m)", "braking_distance_m", "{:.0f}"),
        ("braking time (s)", "braking_time_s", "{:.1f}"),
        ("max coupler force (kN)", "max_coupler_force_kN", "{:.0f}"),
        ("wagon with max force", "max_force_wagon", "{}"),
    ]
    head = f"{'':26s}{'experiment':>12s}{'paper lookup':>14s}{'paper wedge':>13s}{'this run':>12s}"
    lines = [f"170 kPa full-service braking from {r['initial_speed_kmh']} km/h, "
             f"{r['n_vehicles']} vehicles, {gear} gears (paper Table 3)", head]
    for label, key, fmt in rows:
        cells = [fmt.format(PAPER[c][key]) for c in ("experiment", "lookup", "wedge")]
        val = r[key]
        mine = "-" if val is None else fmt.format(val)
        lines.append(f"{label:26s}{cells[0]:>12s}{cells[1]:>14s}{cells[2]:>13s}{mine:>12s}")
    lines.append(f"brake model: {r.get('brake_model', 'calibrated')}")
    lines.append(f"max force behind vehicle {r['max_force_vehicle']} (from the head, all "
                 "vehicles counted)")
    lines.append(timing_report(r))
    return "\n".join(lines)


def prepare(args):
    """For sweeps: the compiled train of ``args`` and one stop per scenario."""
    train = study_train(args)
    model = ltd.compile(train)
    t = np.linspace(0.0, T_END, int(round(T_END / DT)) + 1)

    def evaluate(params, initial):
        res = ltd.simulate(model, t, params=params, initial=initial, progress=False,
                           **TOLERANCES)
        a = analyse(train, res)
        return {k: a[k] for k in HEADLINE} | {
            "wall_time_s": res.wall_time, "solver_steps": int(res.stats.get("nsteps", 0))}

    return model, evaluate


#: ``ltd run full-braking --compare docs/results/full_braking.json`` (CI's main job): how far a
#: fresh run may lie from the committed one.  From the run-to-run scatter in
#: docs/validation.md (benchmarks/bench_standstill.py: ten initial speeds 79.6 + k 1e-5 km/h,
#: the perturbation a platform's rounding or another residual backend amounts to): distance
#: and time moved by less than 0.02 %, so 0.5 % (about 5 m and 0.4 s) only catches a change
#: of a Table 3 row; the wedge's maximum force spreads over about 2 % of its level at a few
#: neighbouring front-half vehicles (the generated table there), so 2.5 % and +-5 vehicles;
#: the middle-rear peak (vehicle ~155) taking over is a change of the headline and fails.
PINNED = {
    "gear": ("abs", 0), "initial_speed_kmh": ("abs", 0), "n_vehicles": ("abs", 0),
    "braking_distance_m": ("rel", 0.005), "braking_time_s": ("rel", 0.005),
    "max_coupler_force_kN": ("rel", 0.025), "max_force_vehicle": ("abs", 5),
}

STUDY = Study("full-braking", "170 kPa full-service stop of the 1+1 heavy-haul train "
              "(paper Table 3, Fig. 10)", add_arguments, run, report, prepare,
              tolerances=PINNED, check=check)
