"""Cycle braking on a long descent: repeated application and release under dynamic brake.

The 1+1 train of studies/consists/shuohuang_1p1.toml (calibrated brake timing) starts
at ``--speed-kmh`` (60) at the top of a ``--grade`` (-10 per mille) descent of
``--descent-m`` (5 km, then level: the bottom), both locomotives at full dynamic brake
from t = 2 s (the slave 3.5 s later by radio).  The dynamic brake alone does not hold
the train on this grade (see ``cycle-braking``), so the driver cycles the air brake:
a ``--reduction-kPa`` (50) service application every ``--apply-s + --release-s``
seconds from t = 20 s, held ``--apply-s`` (30 s) and released for ``--release-s``
(60 s), ``--cycles`` (5) times (components.train.brake_commands).  All of it is an
ASSUMPTION of a plausible driving pattern; the point is what the brake does:

* the auxiliary reservoir of each wagon recharges only from its local brake pipe, with
  the 30 s charging time constant, while the pipe refills from the locomotives' feed
  valves (``release_rate``, slower far from them: the consist's distance law); a
  reservoir that has not recharged when the next application comes gives a lower
  cylinder pressure (components.brakes.control_valve).  The study reports the auxiliary
  pressure of every wagon just before each application (minimum, mean, and at the head
  wagon, the wagon behind the slave and the last wagon);
* the largest draft and buff coupler force of each cycle (from one application to the
  next), with the vehicle behind which it acts;
* the energy of the run (components.train.energy).

The output grid is 0.1 s (the run is minutes long): coupler-force spikes shorter than
that may be under-sampled (full-braking's 10 ms grid, docs/validation.md).
"""

import argparse

import ltdmodel.studies
import numpy as np
from ltdmodel.components.data.catalogue import brake_data
from ltdmodel.components.train.brake_commands import BrakeCommand
from ltdmodel.components.train.energy import balance_error, energy_figure, energy_MJ, energy_report
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.components.train.record import built
from ltdmodel.components.vehicles.track import Track
from ltdmodel.studies.rigs import (
    add_brake_model,
    add_gear_and_wagons,
    build_train,
    proxy_wagons,
    run_braking,
    series,
    timing_report,
)

from ltdmodel.cli.study import Study, integer, number, save_figure

DT = 0.1  # s, output grid
T_FIRST = 20.0  # s, first application


def schedule(cycles, apply_s, release_s, reduction):
    """[(BrakeCommand), ...]: application at T_FIRST + i (apply_s + release_s), release
    apply_s later."""
    cmds = []
    for i in range(cycles):
        t0 = T_FIRST + i * (apply_s + release_s)
        cmds += [BrakeCommand(t0, "service", reduction), BrakeCommand(t0 + apply_s, "release")]
    return cmds


def build(args):
    track = Track([0.0, args.descent_m, args.descent_m + 50.0], [args.grade, args.grade, 0.0],
                  name="descent")
    cmds = schedule(args.cycles, args.apply_s, args.release_s, args.reduction_kpa * 1e3)
    return build_train(args.gear, args.wagons, args.speed_kmh, brake_commands=cmds,
                       track=track, efforts=[(2.0, -1.0)],
                       brake=getattr(args, "brake", "calibrated")), cmds


def add_arguments(p):
    add_gear_and_wagons(p)
    add_brake_model(p)
    p.add_argument("--speed-kmh", type=number(at_least=0), default=60.0,
                   help="initial speed (km/h)")
    p.add_argument("--grade", type=number(), default=-10.0,
                   help="grade (per mille, - downhill)")
    p.add_argument("--descent-m", type=number(above=0), default=5000.0,
                   help="length of the descent (m)")
    pipe_kpa = brake_data().pipe_pressure / 1e3  # a reduction empties the pipe at most
    p.add_argument("--reduction-kPa", dest="reduction_kpa",
                   type=number(above=0, at_most=pipe_kpa), default=50.0,
                   help=f"service reduction of each application (kPa, at most the charged "
                        f"pipe pressure, {pipe_kpa:g})")
    p.add_argument("--apply-s", type=number(above=0), default=30.0,
                   help="application held (s)")
    p.add_argument("--release-s", type=number(above=0), default=60.0,
                   help="release before the next (s)")
    p.add_argument("--cycles", type=integer(1), default=5, help="number of applications")


def run(args):
    inputs = ("descent-cycle-braking", args.gear, args.wagons, args.speed_kmh, args.grade,
              args.descent_m, args.reduction_kpa, args.apply_s, args.release_s, args.cycles,
              getattr(args, "brake", "calibrated"))
    # the train's record and compiled model, from the model cache on a warm run
    small = argparse.Namespace(**{**vars(args), "wagons": proxy_wagons()})
    train, model, build_s = built(inputs, lambda: build(args)[0], (ltdmodel.studies,),
                                  proxy=lambda: build(small)[0])
    cmds = schedule(args.cycles, args.apply_s, args.release_s, args.reduction_kpa * 1e3)
    t_end = T_FIRST + args.cycles * (args.apply_s + args.release_s)
    model, res, compile_time = run_braking(train, t_end=t_end, dt=DT, model=model)
    t = res.t
    brakes = train.brakes
    names = ["veh1.v", "s_head"] + train.coupling_force_names() + [
        f"{b.name}.p_aux" for b in brakes] + [f"{b.name}.p" for b in brakes]
    Y = series(res, names)
    nc = len(train.couplings)
    v, s = Y[0], Y[1]
    F = Y[2:2 + nc]
    aux = Y[2 + nc:2 + nc + len(brakes)]
    cyl = Y[2 + nc + len(brakes):]
    slave = next(k for k, kind in enumerate(train.kinds) if kind == "locomotive" and k > 0) \
        if train.kinds.count("locomotive") > 1 else None
    picks = {"head_wagon": 0, "last_wagon": len(brakes) - 1}
    if slave is not None:
        picks["wagon_behind_slave"] = next(i for i, b in enumerate(brakes)
                                           if int(b.name[3:]) - 1 > slave)
    starts = [c.time for c in cmds if c.kind == "service"]
    cycles = []
    for i, t0 in enumerate(starts):
        t1 = starts[i + 1] if i + 1 < len(starts) else t[-1] + DT
        j0 = int(np.searchsorted(t, t0))
        win = (t >= t0) & (t < t1)
        Fw = F[:, win]
        jd, kd = np.unravel_index(int(np.argmax(Fw)), Fw.shape)
        jb, kb = np.unravel_index(int(np.argmin(Fw)), Fw.shape)
        row = {
            "application_time_s": t0,
            "aux_before_kPa": {"min": float(aux[:, j0].min() / 1e3),
                               "mean": float(aux[:, j0].mean() / 1e3),
                               **{k: float(aux[i_b, j0] / 1e3) for k, i_b in picks.items()}},
            "max_cylinder_kPa": {"min_over_wagons": float(cyl[:, win].max(axis=1).min() / 1e3),
                                 "max_over_wagons": float(cyl[:, win].max() / 1e3)},
            "max_draft_kN": float(Fw[jd, kd] / 1e3), "max_draft_vehicle": int(jd + 1),
            "max_buff_kN": float(-Fw[jb, kb] / 1e3), "max_buff_vehicle": int(jb + 1),
            "speed_kmh_at_application": float(v[j0] * 3.6),
            "min_speed_kmh": float(v[win].min() * 3.6),
            "max_speed_kmh": float(v[win].max() * 3.6),
        }
        cycles.append(row)
    tail_pos = s - train.length
    at_bottom = np.flatnonzero(tail_pos > args.descent_m + 50.0)
    energy = energy_MJ(res)
    out = {
        "gear": args.gear,
        "grade_per_mille": args.grade,
        "descent_m": args.descent_m,
        "initial_speed_kmh": args.speed_kmh,
        "reduction_kPa": args.reduction_kpa,
        "apply_s": args.apply_s,
        "release_s": args.release_s,
        "cycles": cycles,
        "tail_at_bottom_time_s": float(t[at_bottom[0]]) if at_bottom.size else None,
        "head_distance_m": float(s[-1]),
        "final_speed_kmh": float(v[-1] * 3.6),
        "energy_MJ": energy,
        "energy_balance_error": balance_error(energy),
        "n_vehicles": train.n_vehicles,
        "compile_time_s": build_s + compile_time,
        "wall_time_s": res.wall_time,
        "solver_steps": int(res.stats.get("nsteps", 0)),
        **brake_timing(train, res),
        "figures": [],
    }
    if not args.no_plots:
        out["figures"] = plots(args, train, t, v, F, aux, cyl, picks, starts, cycles, energy)
    # the cycle list prints as part of the JSON object (not as a study's case list)
    return out


def plots(args, train, t, v, F, aux, cyl, picks, starts, cycles, energy):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    fig, axs = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    axs[0].plot(t, v * 3.6)
    axs[0].set_ylabel("head speed (km/h)")
    for label, i in picks.items():
        k = int(train.brakes[i].name[3:])
        axs[1].plot(t, aux[i] / 1e3, label=f"{label.replace('_', ' ')} (vehicle {k})")
        axs[2].plot(t, cyl[i] / 1e3, label=f"{label.replace('_', ' ')} (vehicle {k})")
    axs[1].set_ylabel("auxiliary reservoir (kPa)")
    axs[2].set_ylabel("brake cylinder (kPa)")
    axs[1].legend(fontsize=8)
    axs[2].legend(fontsize=8)
    axs[3].plot(t, F.max(axis=0) / 1e3, lw=0.8, label="largest draft (tension)")
    axs[3].plot(t, -F.min(axis=0) / 1e3, lw=0.8, label="largest buff (compression)")
    axs[3].set_ylabel("coupler force (kN)")
    axs[3].legend(fontsize=8)
    axs[3].set_xlabel("time (s)")
    for ax in axs:
        ax.grid(True)
        for t0 in starts:
            ax.axvline(t0, color="grey", ls=":", lw=0.8)
    axs[0].set_title(f"cycle braking on a {args.grade:g} per mille descent under dynamic "
                     f"brake: {args.reduction_kpa:g} kPa for {args.apply_s:g} s, released "
                     f"{args.release_s:g} s ({args.gear} gears)", fontsize=10)
    tag = args.gear if train.brake_model == "calibrated" else f"{args.gear}_{train.brake_model}"
    figs.append(save_figure(fig, args, f"descent_cycle_braking_{tag}.png"))
    fig = energy_figure(energy, f"energy of the descent with cycle braking, {args.gear} gears, "
                        f"{train.brake_model} brake")
    figs.append(save_figure(fig, args, f"descent_cycle_braking_energy_{tag}.png"))
    return figs


def result_table(r):
    """The cycle table and energy line of docs/components.md (the descent study) from a
    result of :func:`run` (its JSON); tests/studies/test_study_tables.py checks the docs
    against docs/results/descent_cycle_braking_wedge.json."""
    rows = ["| cycle | application (s) | aux before, last wagon (kPa) | aux before, head wagon "
            "(kPa) | lowest peak cylinder (kPa) | largest buff (kN) | speed at application "
            "(km/h) |", "|---|---|---|---|---|---|---|"]
    for i, c in enumerate(r["cycles"], start=1):
        aux, cyl = c["aux_before_kPa"], c["max_cylinder_kPa"]
        rows.append(f"| {i} | {c['application_time_s']:.0f} | {aux['last_wagon']:.1f} | "
                    f"{aux['head_wagon']:.1f} | {cyl['min_over_wagons']:.1f} | "
                    f"{c['max_buff_kN']:.0f} (behind vehicle {c['max_buff_vehicle']}) | "
                    f"{c['speed_kmh_at_application']:.1f} |")
    e = r["energy_MJ"]
    rows += ["", "Energy (MJ, work on the train): " + ", ".join(
        f"{k.replace('_', ' ')} {v:.0f}" for k, v in e.items())
        + f" (balance {100 * r['energy_balance_error']:+.4f} %)."]
    return "\n".join(rows)


def report(r):
    lines = [f"Cycle braking on a {r['grade_per_mille']:g} per mille descent of "
             f"{r['descent_m']:.0f} m from {r['initial_speed_kmh']:g} km/h, "
             f"{r['reduction_kPa']:g} kPa for {r['apply_s']:g} s / released {r['release_s']:g} s, "
             f"{r['gear']} gears, {r.get('brake_model', 'calibrated')} brake",
             f"{'cycle':>5s} {'t (s)':>7s} {'aux min':>8s} {'aux mean':>9s} {'aux last':>9s} "
             f"{'cyl min':>8s} {'draft kN':>9s} {'buff kN':>8s} {'v km/h':>7s}"]
    for i, c in enumerate(r["cycles"], start=1):
        a = c["aux_before_kPa"]
        lines.append(f"{i:5d} {c['application_time_s']:7.0f} {a['min']:8.1f} {a['mean']:9.1f} "
                     f"{a['last_wagon']:9.1f} {c['max_cylinder_kPa']['min_over_wagons']:8.1f} "
                     f"{c['max_draft_kN']:9.0f} {c['max_buff_kN']:8.0f} "
                     f"{c['speed_kmh_at_application']:7.1f}")
    lines.append("  (aux: auxiliary-reservoir pressure just before the application, kPa; cyl min: "
                 "the lowest wagon's peak cylinder pressure in the cycle)")
    bottom = r["tail_at_bottom_time_s"]
    lines.append(f"  tail at the bottom at {bottom:.0f} s" if bottom is not None else
                 f"  the tail has not reached the bottom (head at {r['head_distance_m']:.0f} m)")
    lines.append(energy_report(r["energy_MJ"]))
    lines.append("  " + timing_report(r))
    return "\n".join(lines)


STUDY = Study("descent-cycle-braking", "repeated application and release on a long descent "
              "under dynamic brake (auxiliary-reservoir recharge, forces per cycle)",
              add_arguments, run, report)


#: kN: the paper's Fig. 11 largest force of wagon 108 with wedge gears (section 4.2)
PAPER_WEDGE_WAGON108_KN = 580.6


def _pair(cal, pn, fmt="{:.0f}"):
    return f"{fmt.format(cal)} | {fmt.format(pn)}"


def _ends(times):
    """'first / last' of a per-wagon list of times (s), '-' for a wagon never reached."""
    def one(x):
        return "-" if x is None else f"{x:.2f}"
    return f"{one(times[0])} / {one(times[-1])}"


def pneumatic_table(descent_cal, descent_pn, cycle_cal, cycle_pn):
    """docs/validation.md's "Cycle braking with the pneumatic brake": the calibrated and the
    pneumatic brake side by side, from the JSON of ``ltd run cycle-braking --gear wedge``
    (``cycle_*``, paper Fig. 11) and of this study (``descent_*``), each with and without
    ``--brake pneumatic`` (docs/results/; tests/components/test_pneumatic_cycle.py checks
    the docs against them)."""
    c0, c1 = cycle_cal, cycle_pn
    rows = ["| cycle-braking (paper Fig. 11, wedge gears) | paper | calibrated brake | "
            "pneumatic brake |", "|---|---|---|---|",
            f"| largest force of wagon 108 (kN) | {PAPER_WEDGE_WAGON108_KN:.1f} | "
            + _pair(max(c0["max_coupler_force_kN_wagon108"],
                        -c0["min_coupler_force_kN_wagon108"]),
                    max(c1["max_coupler_force_kN_wagon108"],
                        -c1["min_coupler_force_kN_wagon108"])) + " |",
            "| largest force in the train (kN) | - | "
            + _pair(c0["max_coupler_force_kN"], c1["max_coupler_force_kN"]) + " |",
            "| 10 kPa pipe drop, first / last wagon (s after the command) | - | "
            f"{_ends(c0['pipe_drop_time_s'])} | {_ends(c1['pipe_drop_time_s'])} |",
            "| air brake / dynamic brake work (MJ) | - | "
            f"{c0['energy_MJ']['air_brake']:.0f} / {c0['energy_MJ']['dynamic_brake']:.0f} | "
            f"{c1['energy_MJ']['air_brake']:.0f} / {c1['energy_MJ']['dynamic_brake']:.0f} |",
            "| energy balance error (%) | - | "
            + _pair(100 * c0["energy_balance_error"], 100 * c1["energy_balance_error"],
                    "{:+.4f}") + " |",
            "", "| descent-cycle-braking, cycle | aux before, last wagon (kPa) | lowest / "
            "highest peak cylinder (kPa) | largest buff (kN, behind vehicle) | speed at "
            "application (km/h) |", "|---|---|---|---|---|"]
    for i, (a, b) in enumerate(zip(descent_cal["cycles"], descent_pn["cycles"]), start=1):
        ca_, cb = a["max_cylinder_kPa"], b["max_cylinder_kPa"]
        rows.append(
            f"| {i} at {a['application_time_s']:.0f} s, calibrated / pneumatic | "
            f"{a['aux_before_kPa']['last_wagon']:.1f} / {b['aux_before_kPa']['last_wagon']:.1f} | "
            f"{ca_['min_over_wagons']:.0f}-{ca_['max_over_wagons']:.0f} / "
            f"{cb['min_over_wagons']:.0f}-{cb['max_over_wagons']:.0f} | "
            f"{a['max_buff_kN']:.0f} ({a['max_buff_vehicle']}) / "
            f"{b['max_buff_kN']:.0f} ({b['max_buff_vehicle']}) | "
            f"{a['speed_kmh_at_application']:.1f} / {b['speed_kmh_at_application']:.1f} |")
    d0, d1 = descent_cal, descent_pn
    e0, e1 = d0["energy_MJ"], d1["energy_MJ"]

    def bottom(d):
        t = d["tail_at_bottom_time_s"]
        return "not reached" if t is None else f"{t:.0f} s"
    rows += ["", "| descent-cycle-braking, whole run | calibrated brake | pneumatic brake |",
             "|---|---|---|",
             f"| tail at the bottom | {bottom(d0)} | {bottom(d1)} |",
             "| final speed (km/h) | "
             + _pair(d0["final_speed_kmh"], d1["final_speed_kmh"], "{:.1f}") + " |",
             f"| air brake work (MJ) | {_pair(e0['air_brake'], e1['air_brake'])} |",
             f"| dynamic brake work (MJ) | {_pair(e0['dynamic_brake'], e1['dynamic_brake'])} |",
             "| kinetic energy change (MJ) | "
             + _pair(e0["kinetic_change"], e1["kinetic_change"]) + " |",
             "| energy balance error (%) | "
             + _pair(100 * d0["energy_balance_error"], 100 * d1["energy_balance_error"],
                     "{:+.4f}") + " |",
             f"| IDAS steps | {_pair(d0['solver_steps'], d1['solver_steps'])} |"]
    return "\n".join(rows)
