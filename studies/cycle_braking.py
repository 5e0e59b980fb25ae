"""Downhill cycle braking (paper §4.2, Figure 11): a 50 kPa application under dynamic brake.

The paper gives neither the grade nor the speed nor the locomotive effort; assumed here
(docs/validation.md):

* the 1+1 train of ``studies/consists/shuohuang_1p1.toml`` on a constant descent of
  ``GRADE`` = -10 per mille (long heavy-haul descents of this order are what cycle
  braking is for), starting at 70 km/h with slack and gears at rest;
* both locomotives go to full dynamic brake (effort -1, at the 0.1 /s ramp rate) from
  t = 2 s; the slave follows by radio 3.5 s later.  On -10 per mille the dynamic brake
  (2 x 461 kN) and the running resistance do not hold the train (grade force 2.1 MN),
  so it gathers speed slowly: the situation in which a driver makes a cycle
  application;
* a 50 kPa (minimum) reduction is commanded at ``T_APPLY`` = 50 s, when the train has
  bunched against the dynamic brake; the run ends 200 s later, so the figure covers
  250 s around the application (as Figure 11);
* the quantity is the coupler force of the paper's 108th wagon, counted among wagons
  (vehicle 110: HXD1 + 105 wagons + HXD1 + 3 wagons), i.e. of the coupling behind it;
  tension positive.
"""

import ltdmodel.studies
import numpy as np
from ltdmodel.components.data.consist import load_consist
from ltdmodel.components.draft_gears.friction_gear import TABLES
from ltdmodel.components.train.energy import balance_error, energy_MJ
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.components.train.record import built
from ltdmodel.components.train.spec import PARAMETERS
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track
from ltdmodel.studies.rigs import DT, TOLERANCES, add_brake_model, consist_path, series

import ltdmodel as ltd
from ltdmodel.cli.study import Study, save_figure

GRADE = -10.0  # per mille
SPEED_KMH = 70.0
T_APPLY = 50.0  # s
T_END = T_APPLY + 200.0
WAGON = 108


def build(gear, tables="softplus", brake="calibrated"):
    """The study's train; ``tables``: the gears' corner rounding
    (components.draft_gears.friction_gear, "softplus" or "box"); ``brake``: the brake model
    (the pneumatic brake runs the 50 kPa application as one service command, without the
    consist's calibrated pipe-law keys)."""
    spec = load_consist(consist_path())
    params = dict(spec.params)
    if brake == "pneumatic":
        params = {k: v for k, v in params.items()
                  if k not in PARAMETERS or PARAMETERS[k].when != "calibrated"}
    params.update({"reduction": 50e3, "t_brake": T_APPLY, "effort0": 0.0})
    track = Track([0.0], [GRADE], name="descent")
    return Train(spec.name, spec.vehicles, gear=gear, v0=SPEED_KMH / 3.6, track=track,
                 params=params, efforts=[(2.0, -1.0)], gear_options={"tables": tables},
                 brake=brake)


def add_arguments(p):
    p.add_argument("--gear", choices=("lookup", "wedge"), default="wedge",
                   help="draft gear model (default wedge)")
    p.add_argument("--tables", choices=tuple(TABLES), default="softplus",
                   help="corner rounding of the gear tables: softplus (default, the validated "
                        "runs) or box (O(1) lookups)")
    add_brake_model(p)


def run(args):
    options = (args.gear, getattr(args, "tables", "softplus"),
               getattr(args, "brake", "calibrated"))
    # the train's record and compiled model, from the model cache on a warm run
    train, model, build_s = built(("cycle-braking", *options), lambda: build(*options),
                                  (ltdmodel.studies,))
    t = np.linspace(0.0, T_END, int(round(T_END / DT)) + 1)  # full-braking's sampling
    res = ltd.simulate(model, t, **TOLERANCES)
    k = train.wagon_number.index(WAGON)  # 0-based vehicle index
    names = train.coupling_force_names()
    Y = series(res, [names[k], "veh1.v"] + names)
    f108, v = Y[0], Y[1]
    F = Y[2:]
    window = t >= T_APPLY - 50.0
    energy = energy_MJ(res)
    out = {
        "gear": args.gear,
        "max_coupler_force_kN_wagon108": float(f108[window].max() / 1e3),
        "min_coupler_force_kN_wagon108": float(f108[window].min() / 1e3),
        "max_coupler_force_kN": float(np.abs(F[:, window]).max() / 1e3),
        "energy_MJ": energy,
        "energy_balance_error": balance_error(energy),
        "compile_time_s": build_s + res.build_time,  # the JSON's build_time_s
        "wall_time_s": res.wall_time,
        "solver_steps": int(res.stats.get("nsteps", 0)),
        **brake_timing(train, res),
        "figures": [],
    }
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
        ax.plot(t[window] - T_APPLY, f108[window] / 1e3)
        ax.axvline(0.0, color="grey", ls=":")
        ax.set_ylabel(f"coupler force, wagon {WAGON} (kN)\n(tension +)")
        ax.set_title(f"50 kPa application on a {GRADE:g} per mille descent under dynamic "
                     f"brake, {args.gear} gears (paper Fig. 11)")
        ax2.plot(t[window] - T_APPLY, v[window] * 3.6)
        ax2.set_xlabel("time since the brake command (s)")
        ax2.set_ylabel("head speed (km/h)")
        for a in (ax, ax2):
            a.grid(True)
        tag = args.gear if train.brake_model == "calibrated" else \
            f"{args.gear}_{train.brake_model}"
        out["figures"].append(save_figure(fig, args, f"cycle_braking_{tag}.png"))
    return out


def report(r):
    return "\n".join([
        f"Downhill cycle braking (50 kPa, {GRADE:g} per mille, dynamic brake), "
        f"{r['gear']} gears, {r.get('brake_model', 'calibrated')} brake (paper §4.2, Fig. 11)",
        f"  coupler force of wagon {WAGON}: max {r['max_coupler_force_kN_wagon108']:.0f} kN, "
        f"min {r['min_coupler_force_kN_wagon108']:.0f} kN (tension +)",
        "  paper: max 670.3 kN (lookup), 580.6 kN (wedge)",
        f"  largest |coupler force| in the train: {r['max_coupler_force_kN']:.0f} kN",
        f"  integrate {r['wall_time_s']:.2f} s",
    ])


STUDY = Study("cycle-braking", "50 kPa application on a long descent under dynamic brake "
              "(paper §4.2, Fig. 11)", add_arguments, run, report)
