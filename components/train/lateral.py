"""Lateral outputs of a train on a curved route: coupler angles, the couplings' lateral
forces, each vehicle's bogie lateral forces and wheel L/V (components.vehicles.curving).

Declared by the Train only when its track has a curve (``Track.curved``), as outputs
(evaluated on demand after a run, never in the equations: a straight route has none and
pays nothing).  Quasi-static, at each output time, from the run's own coupler forces,
speeds and track positions:

* coupling k (between vehicles k and k + 1) lies at the rear end of vehicle k,
  ``trk{k}.s - length_k / 2``; its angles are those of a constant curve of the local
  curvature there (``coupler_angles``); ``cpl{k}_angle`` (rad) is the mean of its angles
  at the two bodies, ``cpl{k}_lateral`` (N, outwards > 0) ``-f sin(cpl{k}_angle)``
  (``f``: the coupler force, tension > 0: buff pushes the couplers outwards);
* vehicle k carries at its front pivot the lateral force of coupling k - 1 and at its
  rear pivot that of coupling k (each at its own angle), on its bogies as a beam on two
  supports, plus half of ``m a`` each, ``a = v^2 kappa - g h / s`` the cant deficiency at
  its centre (``veh{k}_cant_deficiency``, m/s^2): ``veh{k}_front_bogie_lateral`` and
  ``veh{k}_rear_bogie_lateral`` (N), and ``veh{k}_LV``, the larger of the two bogies'
  flanging-wheel L/V (``wheel_lv_expression``; inf: a wheel unloaded, the vehicle would
  tip).

A vehicle is one body with the geometry of its catalogue type's ``[TYPE.geometry]``
(for a vehicle of several sections: of an end section, which sets its coupler angles) and
the wheels of its axles.  A coupling or vehicle whose types (its own or a neighbour's)
have no geometry has no lateral outputs; ``lateral_summary`` says which types.
"""

import casadi as ca
import numpy as np
from ltdmodel.components.train.outputs import Reduction
from ltdmodel.components.vehicles import curving

#: the summary keys, all None on a route without curves
SUMMARY_KEYS = ("max_LV", "max_LV_vehicle", "max_LV_time_s", "max_LV_position_m",
                "max_lateral_coupler_kN")


def declare_lateral_outputs(train):
    """Declare the lateral outputs on a Train with track forces (module docstring); sets
    ``train.lateral`` = {"coupler": [(k, name)], "LV": [(k, name)]}, empty when the
    route has no curve."""
    train.lateral = {"coupler": [], "LV": []}
    if not train.track.curved:
        return
    track, types = train.track, train.types
    geometry = [t.geometry for t in types]
    s = [tf.s for tf in train.track_forces]
    on_body = {}  # (vehicle k, "front" | "rear") -> lateral force of its coupling there
    for k, cpl in enumerate(train.couplings, start=1):
        ahead, behind = geometry[k - 1], geometry[k]
        if ahead is None or behind is None:
            continue
        kappa = track.curvature_at(s[k - 1] - types[k - 1].length / 2)
        psi_a, psi_b = curving.coupler_angles(kappa, ahead, behind)
        on_body[(k, "rear")] = -cpl.f * ca.sin(psi_a)
        on_body[(k + 1, "front")] = -cpl.f * ca.sin(psi_b)
        psi = (psi_a + psi_b) / 2
        train.output(f"cpl{k}_angle", psi, "rad", f"coupler angle of coupling {k}")
        train.output(f"cpl{k}_lateral", -cpl.f * ca.sin(psi), "N",
                     f"lateral force of coupling {k} (outwards > 0)")
        train.lateral["coupler"].append((k, f"cpl{k}_lateral"))
    n = len(types)
    for k, (t, veh) in enumerate(zip(types, train.vehicles), start=1):
        g = t.geometry
        ends = [(k, "front") if k > 1 else None, (k, "rear") if k < n else None]
        if g is None or any(e is not None and e not in on_body for e in ends):
            continue
        front, rear = (on_body[e] if e is not None else 0.0 for e in ends)
        kappa, cant = track.curvature_at(s[k - 1]), track.cant_at(s[k - 1])
        acc = veh.v * veh.v * kappa - curving.G * cant / curving.RAIL_SPACING
        y_front, y_rear = curving.bogie_lateral_forces(front, rear, g.a, g.b)
        y_front, y_rear = y_front + veh.mass * acc / 2, y_rear + veh.mass * acc / 2
        wheels = 2 * t.axles
        lv = [curving.wheel_lv_expression(y, veh.mass, wheels, acc, g.cg_height)
              for y in (y_front, y_rear)]
        train.output(f"veh{k}_cant_deficiency", acc, "m/s^2",
                     f"unbalanced lateral acceleration of vehicle {k} (outwards > 0)")
        train.output(f"veh{k}_front_bogie_lateral", y_front, "N",
                     f"lateral force on the front bogie of vehicle {k} (outwards > 0)")
        train.output(f"veh{k}_rear_bogie_lateral", y_rear, "N",
                     f"lateral force on the rear bogie of vehicle {k} (outwards > 0)")
        train.output(f"veh{k}_LV", ca.fmax(*lv), "-", f"largest wheel L/V of vehicle {k}")
        train.lateral["LV"].append((k, f"veh{k}_LV"))


def _declared(train):
    return getattr(train, "lateral", None) or {"coupler": [], "LV": []}


def lateral_peaks(train):
    """What :func:`lateral_summary` reads, as peaks of a summary's pass
    (components.train.outputs.Reduction): the largest wheel L/V ("LV") and the largest
    magnitude of the lateral coupler forces ("coupler")."""
    lateral = _declared(train)
    return {"LV": ([n for _, n in lateral["LV"]], False),
            "coupler": ([n for _, n in lateral["coupler"]], True)}


def lateral_summary(train, res, reduction=None):
    """(the summary's SUMMARY_KEYS, warnings) of a run: the largest wheel L/V with its
    vehicle, time and the vehicle's track position, and the largest lateral coupler force
    (kN, magnitude); all None without lateral outputs (a route without curves).  Warns
    above curving.LV_LIMIT, of an unloaded wheel, and of the types without geometry.
    ``reduction``: a summary's pass holding :func:`lateral_peaks`
    (components.train.outputs.Reduction), else one is made here: the maxima chunk by
    chunk, not the outputs over every time."""
    out = dict.fromkeys(SUMMARY_KEYS)
    lateral = _declared(train)
    if reduction is None:
        reduction = Reduction.run(res, peaks=lateral_peaks(train))
    warnings = []
    missing = sorted({t.name for t in train.types if t.geometry is None})
    if train.track.curved and missing:
        warnings.append("curving: no lateral forces or L/V for vehicles of the types "
                        f"{', '.join(missing)} or coupled to them: their catalogue entries "
                        "have no [TYPE.geometry] table")
    if lateral["coupler"]:
        out["max_lateral_coupler_kN"] = float(np.max(reduction.peaks["coupler"].value) / 1e3)
    if lateral["LV"]:
        ks = [k for k, _ in lateral["LV"]]
        peaks = reduction.peaks["LV"]
        j, i = peaks.argmax()
        lv, s = peaks.value[j], res[f"trk{ks[j]}.s"][i]
        out.update({"max_LV": float(lv), "max_LV_vehicle": ks[j],
                    "max_LV_time_s": float(res.t[i]), "max_LV_position_m": float(s)})
        if not np.isfinite(lv):
            warnings.append(f"curving: vehicle {ks[j]}'s flanging wheel is unloaded at "
                            f"t = {res.t[i]:.2f} s (the cant-deficiency load transfer exceeds "
                            "its static load): the vehicle would tip")
        elif lv > curving.LV_LIMIT:
            warnings.append(f"curving: wheel L/V {lv:.2f} of vehicle {ks[j]} at "
                            f"t = {res.t[i]:.2f} s ({s:.0f} m) is above "
                            f"{curving.LV_LIMIT:g}, the AAR's single-wheel limit (AAR MSRP "
                            "C-II, Chapter XI)")
    return out, warnings
