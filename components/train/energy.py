"""Energy accounting of a train: power outputs and their integrals over a result's grid.

Every Train declares these outputs (W, the power each group of forces puts INTO the
vehicles' motion; negative when it takes energy out), and ``kinetic_energy`` (J):

* ``power_traction``: sum over locomotives of max(F v, 0) (F: the locomotive's force);
* ``power_dynamic_brake``: sum over locomotives of min(F v, 0);
* ``power_air_brake``: minus the sum of the tread-brake forces (wagons, the
  locomotives' own brakes if modelled, and the applied hand brakes) times the speeds;
* ``power_resistance_grade``: running resistance, grade and curve forces times speeds;
* ``power_draft_gears``: the couplings' forces on the vehicles times their speeds, i.e.
  minus the power the couplings (slack, springs, friction) take in.

Newton's law of each vehicle, summed over the train, makes their sum exactly
``d(kinetic_energy)/dt``.  :func:`energy_MJ` integrates them over ``res.t`` with the
trapezoidal rule, so the balance closes to the quadrature error of the output grid
(tests/components/test_brake_cycle.py: well within 0.5 % on a 10 ms grid).  Outputs are evaluated
after the run and never enter the equations.
"""

import casadi as ca
import numpy as np
from ltdmodel.components.train.outputs import series

from ltdmodel.modelling.templates import expression_template

#: energy_MJ key -> output name
ENERGY_OUTPUTS = {
    "traction": "power_traction",
    "dynamic_brake": "power_dynamic_brake",
    "air_brake": "power_air_brake",
    "resistance_and_grade": "power_resistance_grade",
    "draft_gears": "power_draft_gears",
}


def _power_in(flange):
    """Power (W) a component puts into the vehicle it is connected to: -f v."""
    return -flange.f * flange.v


#: terms per call of the sums' templates (a sum over a train is a chain of such calls)
CHUNK = 32


@expression_template
def power_sum(acc, *fv):
    """``acc`` plus each ``-f v`` of ``fv`` = f1, v1, f2, v2, ... in turn (as
    :func:`_power_in` and ``+``: the same operations, once per chunk in Python)."""
    for f, v in zip(fv[0::2], fv[1::2]):
        acc = acc + -f * v
    return acc


@expression_template
def resistance_sum(acc, *Rv):
    """``acc`` minus each ``R v`` of ``Rv`` = R1, v1, ... in turn."""
    for R, v in zip(Rv[0::2], Rv[1::2]):
        acc = acc - R * v
    return acc


@expression_template
def kinetic_sum(acc, *mv):
    """``acc`` plus each ``0.5 m v v`` of ``mv`` = m1, v1, ... in turn."""
    for m, v in zip(mv[0::2], mv[1::2]):
        acc = acc + 0.5 * m * v * v
    return acc


def _chained(law, acc, pairs):
    """``law`` over ``pairs`` (of SX scalars) CHUNK at a time, from ``acc``."""
    for i in range(0, len(pairs), CHUNK):
        acc = law(acc, *(x for pair in pairs[i:i + CHUNK] for x in pair))
    return acc


def declare_energy_outputs(train):
    """Declare the power outputs and ``kinetic_energy`` on a Train (see the module)."""
    zero = ca.SX(0)
    trac, dyn = zero, zero
    for loco in train.locomotives:
        P = _power_in(loco.flange)
        trac = trac + ca.fmax(P, 0)
        dyn = dyn + ca.fmin(P, 0)
    braking = (list(train.brakes) + list(getattr(train, "loco_brakes", []))
               + list(getattr(train, "hand_brakes", [])))
    air = _chained(power_sum, zero, [(b.flange.f, b.flange.v) for b in braking])
    res = _chained(resistance_sum, zero,
                   [(veh._outputs["resistance"][0], veh.v) for veh in train.vehicles])
    res = _chained(power_sum, res, [(tf.flange.f, tf.flange.v) for tf in train.track_forces])
    gears = _chained(power_sum, zero, [(fl.f, fl.v) for c in train.couplings
                                        for fl in (c.flange_a, c.flange_b)])
    ke = _chained(kinetic_sum, zero, [(veh.mass, veh.v) for veh in train.vehicles])
    train.output("power_traction", trac, "W", "traction power at the rail (into the train)")
    train.output("power_dynamic_brake", dyn, "W", "dynamic-brake power (negative: taken out)")
    train.output("power_air_brake", air, "W", "air-brake (shoe friction) power (negative)")
    train.output("power_resistance_grade", res, "W",
                 "running-resistance, grade and curve power (into the train)")
    train.output("power_draft_gears", gears, "W",
                 "power of the coupling forces on the vehicles (negative: absorbed)")
    train.output("kinetic_energy", ke, "J", "kinetic energy of the train")


def energy_output_names(prefix=""):
    """The outputs :func:`energy_MJ` reads: the powers, then ``kinetic_energy``."""
    return [prefix + n for n in ENERGY_OUTPUTS.values()] + [prefix + "kinetic_energy"]


def energy_MJ(res, upto=None, prefix="", values=None):
    """Work (MJ) done on the train by each group of forces over ``res.t`` (up to time
    ``upto`` s if given), and ``kinetic_change`` (MJ); the first five sum to the last.
    ``prefix``: the train's path in the model ('' when the train is the root); ``values``:
    name -> row already evaluated (components.train.outputs.series)."""
    Y = series(res, energy_output_names(prefix), values)
    t = res.t
    keep = t <= upto if upto is not None else np.ones(t.size, bool)
    t = t[keep]
    out = {}
    for key, row in zip(ENERGY_OUTPUTS, Y[:-1]):
        y = row[keep]
        out[key] = float(np.sum(np.diff(t) * (y[1:] + y[:-1]) / 2) / 1e6)
    ke = Y[-1][keep]
    out["kinetic_change"] = float((ke[-1] - ke[0]) / 1e6)
    return out


def balance_error(energy):
    """(sum of the works - kinetic change) / |kinetic change| of an energy_MJ dict."""
    total = sum(energy[k] for k in ENERGY_OUTPUTS)
    return (total - energy["kinetic_change"]) / abs(energy["kinetic_change"])


def energy_figure(energy, title):
    """A bar figure (matplotlib) of an energy_MJ dict: each work and the kinetic change."""
    import matplotlib.pyplot as plt

    keys = list(ENERGY_OUTPUTS) + ["kinetic_change"]
    labels = ["traction", "dynamic\nbrake", "air brake", "resistance\nand grade",
              "draft gears", "kinetic\nchange"]
    vals = [energy[k] for k in keys]
    fig, ax = plt.subplots(figsize=(8, 3.8))
    colours = ["tab:blue"] * len(ENERGY_OUTPUTS) + ["tab:grey"]
    ax.bar(labels, vals, color=colours)
    for i, v in enumerate(vals):
        ax.annotate(f"{v:.0f}" if abs(v) >= 10 else f"{v:.1f}", (i, v), ha="center",
                    va="bottom" if v >= 0 else "top", fontsize=8)
    ax.axhline(0.0, color="black", lw=0.8)
    lo, hi = min(vals + [0.0]), max(vals + [0.0])
    ax.set_ylim(lo - 0.12 * (hi - lo), hi + 0.12 * (hi - lo))
    ax.set_ylabel("work on the train (MJ)")
    ax.set_title(title + f"\n(sum of the works - kinetic change: "
                         f"{100 * balance_error(energy):+.3f} % of the kinetic change)",
                 fontsize=10)
    ax.grid(True, axis="y")
    return fig


def energy_report(energy):
    """One line of text for an energy_MJ dict, with its balance error."""
    return ("  energy (MJ, work on the train): "
            + ", ".join(f"{k} {v:.1f}" for k, v in energy.items())
            + f"; balance {100 * balance_error(energy):+.3f} %")
