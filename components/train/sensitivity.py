"""Sensitivities of a train's own outputs, by name (``ltd sensitivity``).

:func:`sensitivity` takes a Train, outputs and parameters by name, and returns the
outputs' values and their derivatives (ltdmodel.solvers.sensitivity, through IDAS), with
a check of the largest ones by central differences of plain runs.

Outputs (:func:`output_specs`):

* ``max_force``, ``max_buff``, ``max_draft``: the largest |coupler force|, buff force
  (compression, reported positive) or draft force (tension) over the couplings and the
  run: the true maximum of the nominal run (on the ``dt`` grid, refined between grid
  points), differentiated by Danskin's theorem (a solvers Maximum: the sensitivity of the
  maximising coupling's force at the time of the maximum), with ``peaks`` saying where it
  lies and whether another peak comes within ``ltdmodel.config.PEAK_TIE_TOLERANCE`` (the derivative
  is then one-sided).  ``smooth_max=True`` differentiates the smooth maximum instead (a
  SmoothMax of sharpness :data:`SHARPNESS`, reference and scale the true maximum); its
  value is reported either way.  ``[3-20]`` or ``[3,5,8]`` chooses the couplings (k of
  ``cpl{k}``, behind vehicle k), ``@T0:T1`` a time window (s): ``max_buff[10-30]@5:25``.
  For the smooth maximum a window hides the signals outside it smoothly
  (:data:`WINDOW_WIDTH`), and the KS mean runs over the whole run;
* ``distance`` (m, the head's distance travelled), ``final_speed`` (m/s, the head's);
* ``energy.TERM`` (J): the work over the run of ``traction``, ``dynamic_brake``,
  ``air_brake``, ``resistance_grade`` or ``draft_gears`` (components.train.energy);
* any variable or output of the model (``cpl3.f``, ``veh10.v``): its final value.

Parameters (:func:`select_parameters`): names (``h1``, ``slave_lag``, ``veh3.mass``),
patterns (``cpl*.k``, ``veh*.mass``: fnmatch over the model's parameter names), a vehicle
type's (``C80.mass``: the parameter of every vehicle of that type) and the commands' times
and reductions as ``brake.commands[i].time``, ``brake.commands[i].reduction`` and
``schedule[i].time`` (i from 1, as listed; ``brake_t{i}``, ``brake_reduction{i}``,
``effort_t{i}``; a ramped command's ``schedule[i].ramp``, ``effort_ramp{i}``).

The derivatives include the equilibrium start's own (``initial=train.equilibrium_start``),
since plain runs recompute it: docs/optimisation.md, "Why the adjoint was wrong on a
user's train".
"""

import fnmatch
import re

import numpy as np

import ltdmodel as ltd
from ltdmodel.config import MAXIMUM_TOLERANCE_FACTOR
from ltdmodel.errors import ModelError
from ltdmodel.solvers.sensitivity import (
    Final,
    Maximum,
    Quadrature,
    SmoothMax,
    sensitivities,
    tightened,
)

#: KS sharpness of the max_* outputs (docs/optimisation.md, "Choosing the sharpness")
SHARPNESS = 200.0
#: IDAS tolerances of the sensitivities and of the plain runs that check them: the
#: adjoint of a peak force needs them (docs/optimisation.md, issue 26's section); forward
#: sensitivities of six parameters on the 43-vehicle sample consist took more than
#: 100,000 steps by 128 s at these tolerances, hence the larger step budget
TOLERANCES = {"reltol": 1e-6, "abstol": 1e-8, "max_num_steps": 2_000_000}
#: s: the width of the smooth steps that close a time window
WINDOW_WIDTH = 1e-3
#: relative step of the finite-difference check (each side) it starts with
FD_STEP = 0.01
#: the check's step shrinks by this factor while the maximiser (coupling and peak) is not
#: the same at p (1 + h) and p (1 - h) as at p, or the two one-sided differences disagree
FD_SHRINK = 10.0
#: the smallest step of the check: 100 times the plain runs' reltol (1e-6), whose true
#: maxima scatter by 4e-7 (the sample consist) to 2e-6 (the 8-vehicle test train) of
#: themselves between reltol 1e-6 and 1e-8, i.e. by about 0.01 in d ln y / d ln p at
#: this step (docs/optimisation.md, "The central-difference check")
FD_MIN_STEP = 1e-4
#: the plain runs' scatter, relative: one-sided differences that differ by less than this
#: times the output (over the step) count as agreeing
FD_NOISE = 2e-6
#: the peak of a run at p (1 +- h) is the nominal one if it is on the same coupling and
#: within this many seconds per unit of relative step of its time (a smooth peak moves
#: in proportion to the step: 0.5 s at 1 %, 5 ms at 0.01 %; a peak of another event does not)
FD_PEAK_SHIFT = 50.0
#: the check of a sensitivity warns above this relative difference
FD_WARNING = 0.10
#: how many of the largest sensitivities are checked
FD_CHECKED = 3

ENERGY_TERMS = ("traction", "dynamic_brake", "air_brake", "resistance_grade", "draft_gears")
_MAX = re.compile(r"^(max_force|max_buff|max_draft)(?:\[([0-9,\- ]+)\])?"
                  r"(?:@([0-9.eE+\-]+):([0-9.eE+\-]+))?$")
_ALIASES = [(re.compile(r"^brake\.commands\[(\d+)\]\.time$"), "brake_t{}"),
            (re.compile(r"^brake\.commands\[(\d+)\]\.position$"), "brake_x{}"),
            (re.compile(r"^brake\.commands\[(\d+)\]\.reduction$"), "brake_reduction{}"),
            (re.compile(r"^schedule\[(\d+)\]\.time$"), "effort_t{}"),
            (re.compile(r"^schedule\[(\d+)\]\.position$"), "effort_x{}"),
            (re.compile(r"^schedule\[(\d+)\]\.effort$"), "effort{}"),
            (re.compile(r"^schedule\[(\d+)\]\.ramp$"), "effort_ramp{}")]


def _couplings(train, text, name):
    """The coupling numbers k of ``[3-20]`` / ``[3,5]`` (all when None)."""
    n = len(train.couplings)
    if text is None:
        return list(range(1, n + 1))
    ks = []
    for part in text.replace(" ", "").split(","):
        lo, _, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi or lo)
        except ValueError:
            raise ModelError(f"output '{name}': couplings must be numbers or ranges "
                             f"like [3-20] or [3,5], got [{text}]") from None
        if not 1 <= a <= b <= n:
            raise ModelError(f"output '{name}': couplings {part} outside 1-{n} (the train "
                             f"has {n} couplings)")
        ks += range(a, b + 1)
    return sorted(set(ks))


class _Peak:
    """A max_* output: its SmoothMax and the true maximum of a run."""

    def __init__(self, train, name, t_end):
        m = _MAX.match(name)
        self.name, kind = name, m.group(1)
        self.sign = {"max_force": 0, "max_buff": -1, "max_draft": 1}[kind]
        self.forces = [f"cpl{k}.f" for k in _couplings(train, m.group(2), name)]
        self.window = None
        if m.group(3) is not None:
            try:
                a, b = float(m.group(3)), float(m.group(4))
            except ValueError:
                raise ModelError(f"output '{name}': the window must be @T0:T1 in s") from None
            if not 0.0 <= a < b <= t_end:
                raise ModelError(f"output '{name}': the window {a:g}:{b:g} s must lie "
                                 f"within the run, 0 to {t_end:g} s, with T0 < T1")
            self.window = (a, b)

    def _inside(self, t):
        a, b = self.window
        return (t >= a) & (t <= b)

    def maximum(self):
        """The true maximum as a solvers Maximum (differentiated by Danskin's theorem)."""
        if self.sign == -1:
            ys = [_negated(n) for n in self.forces]
        else:
            ys = list(self.forces)
        return Maximum(ys, absolute=self.sign == 0, window=self.window, label=self.name)

    def true_value(self, res):
        return self.maximum().peak(res)["value"]

    def maximiser(self, res):
        """(coupling, time in s) of the true maximum of the run ``res``."""
        peak = self.maximum().peak(res)
        name = peak["signal_name"].lstrip("-").removeprefix("cpl").removesuffix(".f")
        return int(name), float(peak["time"])

    def where(self, peak):
        """JSON of a Maximum's peak: time, coupling, force sign, the second peak."""
        def coupling(name):
            return int(name.lstrip("-").removeprefix("cpl").removesuffix(".f"))

        out = {"time_s": peak["time"], "coupling": coupling(peak["signal_name"]),
               "one_sided": peak["one_sided"], "second_peak": None}
        second = peak["second"]
        if second is not None:
            out["second_peak"] = {"time_s": second["time"],
                                  "coupling": coupling(second["signal_name"]),
                                  "value": abs(second["value"]),
                                  "relative_gap": second["relative_gap"]}
        return out

    def spec(self, res, sharpness):
        top = self.true_value(res)
        scale = top if top > 0 else 1.0
        window = self.window

        def signal(n, sign):
            def build(model):
                y = sign * model.expression(n)
                if window is None:
                    return y
                import casadi as ca

                t = model.t
                inside = (0.5 * (1 + ca.tanh((t - window[0]) / WINDOW_WIDTH))
                          * 0.5 * (1 + ca.tanh((window[1] - t) / WINDOW_WIDTH)))
                return y - 20 * scale * (1 - inside)  # exp(rho (y - c)) ~ 0 outside
            build.__name__ = f"{'-' if sign < 0 else ''}{n}"
            return build

        signs = [1] if self.sign == 1 else [-1] if self.sign == -1 else [1, -1]
        ys = [signal(n, s) for n in self.forces for s in signs]
        return SmoothMax(ys, sharpness, scale=scale, reference=top, label=self.name)


def _negated(name):
    def build(model):
        return -model.expression(name)
    build.__name__ = f"-{name}"
    return build


class _Plain:
    """Another output: a Final or Quadrature and its value from a run."""

    def __init__(self, train, model, name):
        self.name = name
        if name == "distance":
            s0 = train.s0
            self.spec_ = Final(lambda m: m.expression("s_head") - s0, label=name,
                               scale=1e3)
            self.read = lambda res: float(res["s_head"][-1] - s0)
        elif name == "final_speed":
            self.spec_ = Final("veh1.v", label=name, scale=10.0)
            self.read = lambda res: float(res["veh1.v"][-1])
        elif name.startswith("energy."):
            term = name[len("energy."):]
            if term not in ENERGY_TERMS:
                raise ModelError(f"unknown output '{name}': energy terms are "
                                 f"{', '.join('energy.' + e for e in ENERGY_TERMS)}")
            self.spec_ = Quadrature(f"power_{term}", label=name, scale=1e6)
            self.read = lambda res: float(np.trapezoid(res[f"power_{term}"], res.t))
        else:
            try:
                model.expression(name)
            except ModelError as err:
                raise ModelError(f"unknown output '{name}': not max_force, max_buff, "
                                 "max_draft, distance, final_speed, energy.TERM or a "
                                 f"variable of the train ({err})") from None
            self.spec_ = Final(name, label=name)
            self.read = lambda res: float(res[name][-1])

    def true_value(self, res):
        return self.read(res)

    def maximiser(self, res):
        return None

    def spec(self, res, sharpness):
        return self.spec_


def output_specs(train, model, names, t_end):
    """The outputs named ``names`` (see the module)."""
    if not names:
        raise ModelError("give at least one output (--output NAME)")
    out = []
    for name in names:
        if name.startswith("max_"):
            if not _MAX.match(name):
                raise ModelError(f"unknown output '{name}': the largest forces are "
                                 "max_force, max_buff and max_draft, optionally with "
                                 "couplings [3-20] and a window @T0:T1")
            if not train.couplings:
                raise ModelError(f"output '{name}': the train has no couplings")
            out.append(_Peak(train, name, t_end))
        else:
            out.append(_Plain(train, model, name))
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ModelError(f"output '{dup[0]}' is listed twice")
    return out


def select_parameters(train, model, patterns):
    """The model's parameter names that ``patterns`` select (see the module), in order."""
    names = model.parameter_names
    if not patterns:
        raise ModelError("give at least one parameter (--params P[,P...])")
    chosen = []
    for pattern in patterns:
        found = _match(train, names, pattern.strip())
        if not found:
            raise ModelError(f"unknown parameter '{pattern}': no parameter of train "
                             f"'{train.name}' matches it{_hint(names, pattern)}")
        chosen += [n for n in found if n not in chosen]
    return chosen


def _match(train, names, pattern):
    for rx, name in _ALIASES:
        m = rx.match(pattern)
        if m:
            pattern = name.format(int(m.group(1)))
    if pattern in names:
        return [pattern]
    typename, _, key = pattern.partition(".")
    types = {t.name for t in train.types}
    if key and typename in types:
        return [f"veh{k}.{key}" for k, t in enumerate(train.types, start=1)
                if t.name == typename and f"veh{k}.{key}" in names]
    if any(ch in pattern for ch in "*?["):
        return [n for n in names if fnmatch.fnmatchcase(n, pattern)]
    return []


def _hint(names, pattern):
    import difflib

    close = difflib.get_close_matches(pattern, names, n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""


def _start(train):
    return train.equilibrium_start if train.equilibrium is not None else None


def _plain_run(train, model, t, values, tolerances=TOLERANCES):
    start = _start(train)
    initial = start(values) if start is not None and values else None
    return ltd.simulate(model, t, params=values, initial=initial, progress=False,
                        **tolerances)


def check_tolerances(items, smooth_max):
    """IDAS options of the check's plain runs: those of a true maximum's own runs
    (TOLERANCES tightened by MAXIMUM_TOLERANCE_FACTOR, ltdmodel.solvers.sensitivity) when
    a true maximum is checked, else TOLERANCES: at reltol 1e-6 two plain runs' maxima
    differ by up to 2e-6 of themselves, as much as a 0.01 % step moves a weak one
    (docs/optimisation.md, "The central-difference check")."""
    if smooth_max or not any(isinstance(o, _Peak) for o in items):
        return TOLERANCES
    return tightened(TOLERANCES, MAXIMUM_TOLERANCE_FACTOR)


def sensitivity(train, outputs, params, *, t_end, dt=0.01, method="auto",
                normalised=True, sharpness=SHARPNESS, fd_step=FD_STEP, check=FD_CHECKED,
                smooth_max=False):
    """Outputs of ``train`` over ``t_end`` s and their sensitivities to ``params`` (names
    and patterns, see the module), as a JSON-able dict: ``outputs`` {name: value, the true
    maximum for max_*}, ``smooth_maximum`` {name: KS value} (max_* only; the KS of the
    nominal run's grid unless ``smooth_max``), ``smooth_max`` (bool: which of the two the
    max_* sensitivities are of), ``peaks`` {name: where the true maximum lies, see
    :meth:`_Peak.where`} (max_* only),
    ``sensitivities`` {output: {parameter: value}} (d ln y / d ln p when ``normalised``,
    else dy/dp in SI), ``normalised``, ``method`` (``method="auto"``: forward when there
    are no more parameters than outputs, else the adjoint), ``parameters`` {name: value},
    ``finite_difference_check`` {output: {parameter: {"sensitivity",
    "central_difference", "relative_difference", "step", "maximiser_changed"}}} for the
    ``check`` largest sensitivities (central differences of plain runs at p (1 +- step),
    the true values, the start recomputed; the step from ``fd_step`` shrunk while the
    maximiser changes or the sides disagree: :func:`_checked`), ``warnings`` and
    ``stats`` (``maximum_reltol``: the tolerance of the true maxima's runs;
    ``check_reltol``: that of the check's plain runs, :func:`check_tolerances`)."""
    if not t_end > 0:
        raise ModelError(f"t_end must be positive, got {t_end}")
    model = ltd.compile(train)
    t = np.linspace(0.0, t_end, max(int(round(t_end / dt)), 1) + 1)
    items = output_specs(train, model, list(outputs), t_end)
    names = select_parameters(train, model, list(params))
    base = _plain_run(train, model, t, {})
    ks = {o.name: o.spec(base, sharpness) for o in items if isinstance(o, _Peak)}
    specs = [ks[o.name] if smooth_max and o.name in ks
             else o.maximum() if isinstance(o, _Peak) else o.spec(base, sharpness)
             for o in items]
    s = sensitivities(model, t[[0, -1]] if smooth_max else t, specs, names,
                      initial=_start(train), method=method, normalised=normalised,
                      reference=base, **TOLERANCES)
    p0 = model.parameter_vector()
    peaks = s.maxima if not smooth_max else {o.name: o.maximum().peak(base) for o in items
                                             if isinstance(o, _Peak)}
    out = {"outputs": {o.name: o.true_value(base) for o in items},
           "smooth_maximum": {n: s.value(n) if smooth_max else spec.value_on(base)
                              for n, spec in ks.items()},
           "smooth_max": bool(smooth_max),
           "peaks": {o.name: o.where(peaks[o.name]) for o in items if isinstance(o, _Peak)},
           "sensitivities": {o.name: s.gradient(o.name) for o in items},
           "normalised": bool(normalised), "method": s.method,
           "parameters": {n: float(p0[model.parameter_index(n)]) for n in names},
           "t_end_s": float(t_end), "sharpness": float(sharpness),
           "stats": {k: v for k, v in s.stats.items()
                     if k in ("nsteps", "nstepsB", "adjoint_resolved", "backend")},
           "warnings": []}
    tolerances = [m["reltol"] for m in s.maxima.values() if "reltol" in m]
    if tolerances:  # the true maxima's runs, tightened (solvers Maximum tolerance_factor)
        out["stats"]["maximum_reltol"] = min(tolerances)
    for name, where in out["peaks"].items():
        second = where["second_peak"]
        if not smooth_max and where["one_sided"]:
            out["warnings"].append(
                f"{name}: a second peak (coupling {second['coupling']} at "
                f"{second['time_s']:.3f} s) lies within {100 * second['relative_gap']:.2g} % "
                f"of the maximum (coupling {where['coupling']} at {where['time_s']:.3f} s): "
                "the maximum has a kink nearby and its derivative is one-sided")
    if s.stats.get("adjoint_resolved") is False:
        out["warnings"].append(
            f"adjoint: {s.stats['nstepsB']} backward steps against {s.stats['nsteps']} "
            "forward: the smooth maximum's gradient is not resolved; use --method forward")
    tolerances = check_tolerances(items, smooth_max)
    reference = base if tolerances is TOLERANCES else _plain_run(train, model, t, {},
                                                                 tolerances)
    out["stats"]["check_reltol"] = tolerances["reltol"]
    out["finite_difference_check"] = _fd_check(
        items, s, out, normalised, fd_step, check, reference,
        lambda values: _plain_run(train, model, t, values, tolerances))
    return out


def _fd_check(items, s, out, normalised, step, count, base, plain):
    """Central differences of plain runs for the ``count`` largest |sensitivities| of ``s``
    (normalised: compared as d ln y / d ln p; else dy/dp), each at the largest step of
    :func:`_fd_steps` at which the maximiser is the nominal run's on both sides and the two
    one-sided differences agree (:func:`_checked`).  ``out``: the result so far (its
    ``parameters`` and ``warnings``); ``base``: the nominal plain run (at the check's
    tolerances: its outputs are the check's y0);
    ``plain(values)``: a plain run at the parameter values ``values`` (name -> value)."""
    p0 = out["parameters"]
    pairs = []
    for i, o in enumerate(items):
        for j, n in enumerate(s.params):
            v = s.jacobian[i, j]
            if normalised:
                big = abs(v)
            else:  # compare in relative terms: d ln y / d ln p
                y = s.values[i]
                big = abs(v * p0[n] / y) if y else abs(v)
            if np.isfinite(big):
                pairs.append((big, o, n, float(v)))
    pairs.sort(key=lambda x: -x[0])
    check, runs = {}, {}

    def run(n, value):
        if (n, value) not in runs:
            runs[n, value] = plain({n: value})
        return runs[n, value]

    for _, o, n, v in pairs[:count]:
        p = float(p0[n])
        y0 = o.true_value(base)
        entry = _checked(o, n, v, p, y0, o.maximiser(base), run, normalised, step)
        check.setdefault(o.name, {})[n] = {k: entry[k] for k in (
            "sensitivity", "central_difference", "relative_difference", "step",
            "maximiser_changed")}
        if entry["maximiser_changed"]:
            out["warnings"].append(
                f"finite-difference check: d {o.name} / d {n}: the maximum passes to "
                f"another peak ({entry['other']}) within +-{100 * entry['step']:g} % of "
                f"{n}, the smallest step: the derivative is one-sided (that of the peak "
                f"on coupling {entry['nominal'][0]} at {entry['nominal'][1]:.3f} s) and "
                "the central difference is the secant across the kink")
        if not entry["relative_difference"] <= FD_WARNING:
            out["warnings"].append(
                f"finite-difference check: d {o.name} / d {n}: {v:.4g} against central "
                f"differences {entry['central_difference']:.4g} at "
                f"+-{100 * entry['step']:g} % ({100 * entry['relative_difference']:.0f} % "
                "apart): the output is not a smooth function of this parameter at that "
                "step, or the smooth maximum does not follow the true maximum")
    return check


def _fd_steps(step):
    """The relative steps of the check: ``step``, shrunk by :data:`FD_SHRINK` down to
    :data:`FD_MIN_STEP` (``step`` alone if it is already below)."""
    steps = [step]
    while steps[-1] / FD_SHRINK >= FD_MIN_STEP * (1 - 1e-9):
        steps.append(steps[-1] / FD_SHRINK)
    return steps


def _checked(o, n, v, p, y0, nominal, run, normalised, step):
    """The central difference of output ``o`` w.r.t. parameter ``n`` (value ``p``,
    sensitivity ``v``, nominal value ``y0`` and maximiser ``nominal``): a dict with
    ``sensitivity``, ``central_difference``, ``relative_difference``, ``step`` (the
    relative step used), ``maximiser_changed`` (at that step, the smallest, a side's
    maximum is another peak: ``other`` says which) and ``nominal``."""
    for h_rel in _fd_steps(step):
        h = h_rel * abs(p) if p != 0.0 else h_rel
        rp, rm = run(n, p + h), run(n, p - h)
        yp, ym = o.true_value(rp), o.true_value(rm)
        other = [m for m in (o.maximiser(rp), o.maximiser(rm))
                 if nominal is not None and not _same_peak(m, nominal, h_rel)]
        # the one-sided differences (yp - y0) / h and (y0 - ym) / h agree within
        # FD_WARNING, or differ by no more than the plain runs' scatter
        sides_agree = abs(yp - 2 * y0 + ym) <= max(
            FD_WARNING * max(abs(yp - y0), abs(y0 - ym)), FD_NOISE * abs(y0))
        if not other and sides_agree:
            break
    cd = (yp - ym) / (2 * h)
    if normalised:
        cd = cd * p / y0 if y0 else float("nan")
    # no effect by either (a command after the peak: round-off of 1e-24 at most)
    rel = abs(v - cd) / abs(cd) if cd else (0.0 if abs(v) < 1e-9 else float("inf"))
    return {"sensitivity": v, "central_difference": cd, "relative_difference": rel,
            "step": h_rel, "maximiser_changed": bool(other), "nominal": nominal,
            "other": ", ".join(f"coupling {k} at {tk:.3f} s" for k, tk in other)}


def _same_peak(peak, nominal, h_rel):
    """Whether ``peak`` (coupling, time) of a run at p (1 +- h_rel) is the ``nominal``
    one: the same coupling, its time within :data:`FD_PEAK_SHIFT` h_rel (at least 1 ms)."""
    return (peak[0] == nominal[0]
            and abs(peak[1] - nominal[1]) <= max(FD_PEAK_SHIFT * h_rel, 1e-3))
