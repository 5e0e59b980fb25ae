"""Emergency stop of the 1+1 heavy-haul train on level tangent track from 79.6 km/h.

The train of ``full-braking`` (studies/consists/shuohuang_1p1.toml, its calibrated brake
timing) with one brake command, ``emergency`` at t = 0 (components.train.brake_commands): the
emergency wave (``emergency_wave_speed``, ASSUMPTION 280 m/s) from the master, from
the slave after its 3.5 s radio lag and from the tail device, which vents in emergency
(catalogue ``tail_venting = "emergency"``) after ``tail_lag``; the consist's 100 s
``tail_lag`` only keeps the tail out of SERVICE braking, which the command model does
through ``tail_venting``, so the study uses the radio lag of the slave (3.5 s,
ASSUMPTION).  Each valve's cylinder rises in the catalogue's two stages (135 kPa, tau
1 s; 450 kPa, tau 6 s).

Same outputs as ``full-braking`` (definitions there and in docs/validation.md), plus
``energy_MJ`` up to the stop (components.train.energy) and, with ``--with-service``, the
170 kPa full-service stop of the same train under the same command model
(``full_service``).
"""

import time

import ltdmodel.studies
import numpy as np
from ltdmodel.components.train.brake_commands import BrakeCommand
from ltdmodel.components.train.energy import balance_error, energy_figure, energy_MJ, energy_report
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.components.train.record import built
from ltdmodel.studies.rigs import (
    HEADLINE,
    add_brake_model,
    add_gear_and_wagons,
    analyse,
    build_train,
    proxy_wagons,
    run_braking,
    timing_report,
)

from ltdmodel.cli.study import Study, number, save_figure

TAIL_LAG = 3.5  # s: the tail device commanded by radio like the slave (ASSUMPTION)
T_END = 80.0  # s


def build(gear, wagons=None, speed_kmh=79.6, kind="emergency", brake="calibrated"):
    cmd = BrakeCommand(0.0, "emergency") if kind == "emergency" else BrakeCommand(
        0.0, "service", 170e3)
    return build_train(gear, wagons, speed_kmh, params={"tail_lag": TAIL_LAG},
                       brake_commands=[cmd], brake=brake)


def add_arguments(p):
    add_gear_and_wagons(p)
    add_brake_model(p)
    p.add_argument("--speed-kmh", type=number(above=0), default=79.6,
                   help="initial speed (km/h)")
    p.add_argument("--with-service", action="store_true",
                   help="also run the 170 kPa full-service stop with the same model")


def _one(args, kind):
    tb = time.perf_counter()
    options = (args.gear, args.wagons, args.speed_kmh, kind, getattr(args, "brake", "calibrated"))
    # the train's record and compiled model, from the model cache on a warm run
    train, model, _ = built(("emergency-braking", *options), lambda: build(*options),
                            (ltdmodel.studies,),
                            proxy=lambda: build(args.gear, proxy_wagons(), *options[2:]))
    build_s = time.perf_counter() - tb
    model, res, compile_time = run_braking(train, t_end=T_END, model=model)
    a = analyse(train, res, t_cmd=0.0)
    ts = 0.0 + a["braking_time_s"]
    energy = energy_MJ(res, upto=ts if np.isfinite(ts) else None)
    out = {
        "gear": args.gear,
        "command": kind,
        "initial_speed_kmh": args.speed_kmh,
        **{k: a[k] for k in HEADLINE},
        "max_force_signed_kN": a["max_force_signed_kN"],
        "max_force_time_s": a["max_force_time_s"],
        "n_vehicles": train.n_vehicles,
        "energy_MJ": energy,
        "energy_balance_error": balance_error(energy),
        "compile_time_s": build_s + compile_time,
        "wall_time_s": res.wall_time,
        "solver_steps": int(res.stats.get("nsteps", 0)),
        **brake_timing(train, res),
    }
    return out, (train, res, a)


def run(args):
    out, (train, res, a) = _one(args, "emergency")
    other = None
    if getattr(args, "with_service", False):
        full, other = _one(args, "service")
        out["full_service"] = {k: full[k] for k in (
            "braking_distance_m", "braking_time_s", "max_coupler_force_kN",
            "max_force_vehicle", "max_force_wagon", "energy_MJ", "wall_time_s")}
    out["figures"] = [] if args.no_plots else plots(args, train, res, a, other)
    return out


def plots(args, train, res, a, other):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 4.2))
    fig.subplots_adjust(wspace=0.3)
    ax1.plot(res.t, a["v"] * 3.6, label="emergency")
    if other is not None:
        ax1.plot(other[1].t, other[2]["v"] * 3.6, "--", label="170 kPa full service")
    ax1.set_xlabel("time since the brake command (s)")
    ax1.set_ylabel("head speed (km/h)")
    ax1.set_ylim(bottom=0)
    ax1.legend()
    wagons = list(train.brakes)
    # the first wagon, the one farthest from the master and the slave, and the last
    first_slave = next((k for k, kind in enumerate(train.kinds) if kind == "locomotive"
                        and k > 0), len(train.kinds))
    front = [b for b in wagons if int(b.name[3:]) - 1 < first_slave]
    for b in (wagons[0], front[len(front) // 2], wagons[-1]):
        k = int(b.name[3:])
        ax2.plot(res.t, res[f"{b.name}.p"] / 1e3,
                 label=f"vehicle {k} (wagon {train.wagon_number[k - 1]})")
    ax2.set_xlim(0, 40)
    ax2.set_xlabel("time since the brake command (s)")
    ax2.set_ylabel("brake-cylinder pressure (kPa)")
    ax2.legend(fontsize=8)
    k = np.arange(1, len(a["profile_kN"]) + 1)
    ax3.plot(k, a["profile_kN"], lw=1, label="emergency")
    if other is not None:
        ax3.plot(k, other[2]["profile_kN"], lw=1, ls="--", label="170 kPa full service")
    ax3.set_xlabel("vehicle (from the head; coupling behind it)")
    ax3.set_ylabel("largest |coupler force| (kN)")
    ax3.legend()
    for ax in (ax1, ax2, ax3):
        ax.grid(True)
    fig.suptitle(f"emergency stop from {args.speed_kmh} km/h, {args.gear} gears")
    figs.append(save_figure(fig, args, f"emergency_braking_{args.gear}.png"))
    fig = energy_figure(energy_MJ(res, upto=a["braking_time_s"]),
                        f"energy of the emergency stop, {args.gear} gears")
    figs.append(save_figure(fig, args, f"emergency_braking_energy_{args.gear}.png"))
    return figs


def report(r):
    lines = [f"Emergency stop from {r['initial_speed_kmh']} km/h, {r['n_vehicles']} vehicles, "
             f"{r['gear']} gears",
             f"  braking distance {r['braking_distance_m']:.0f} m, time "
             f"{r['braking_time_s']:.1f} s",
             f"  max |coupler force| {r['max_coupler_force_kN']:.0f} kN behind vehicle "
             f"{r['max_force_vehicle']} (wagon {r['max_force_wagon']}) at "
             f"{r['max_force_time_s']:.1f} s"]
    if "full_service" in r:
        f = r["full_service"]
        lines.append(f"  170 kPa full service, same model: {f['braking_distance_m']:.0f} m, "
                     f"{f['braking_time_s']:.1f} s, {f['max_coupler_force_kN']:.0f} kN")
    lines.append(energy_report(r["energy_MJ"]))
    lines.append("  " + timing_report(r))
    return "\n".join(lines)


STUDY = Study("emergency-braking", "emergency stop of the 1+1 heavy-haul train from 79.6 km/h "
              "(two-stage cylinders, emergency wave, tail venting)", add_arguments, run, report)
