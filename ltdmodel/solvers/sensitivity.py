"""Derivatives of scalar outputs of a simulation with respect to parameters, through IDAS.

Parameters stay symbolic in the compiled model, so CasADi can differentiate the
integrator call itself: forward sensitivities (one extra DAE per parameter) or the
adjoint (one backward DAE per output, with checkpointing), instead of finite
differences that would cost one simulation per parameter and lose half the digits.
docs/optimisation.md explains the machinery and the smooth maximum.  The integrator's DAE
is compiled by default (:func:`ltdmodel.codegen.library.sensitivity_dae_function`: the
simulation's vectorised kernels with their derivative kernels), the SX virtual machine the
fallback; ``Sensitivities.stats["backend"]`` says which ran.

An output is a scalar: :class:`Final` (a quantity at the final time),
:class:`Quadrature` (its time integral), :class:`SmoothMax` (a
Kreisselmeier-Steinhauser aggregate of one or several signals over time) or
:class:`Maximum` (their true maximum, differentiated by Danskin's theorem: the derivative
of the maximising signal at the time of the maximum).
"""

import time as _time
import warnings

import casadi as ca
import numpy as np

from ltdmodel.config import (
    ADJOINT_STEP_FRACTION,
    KS_MEAN_MIN,
    KS_SEED_RATIO,
    MAXIMUM_RELTOL_MIN,
    MAXIMUM_STEP_BUDGET_FACTOR,
    MAXIMUM_TOLERANCE_FACTOR,
    PEAK_REFINE_POINTS,
    PEAK_TIE_TOLERANCE,
    RETRY_STEPS_PER_CHECKPOINT,
    SENSITIVITY_DEFAULTS,
    SOLVER_DEFAULTS,
    START_STEP,
)
from ltdmodel.errors import ModelError
from ltdmodel.solvers.simulate import (
    NanWarnings,
    check_initial,
    diagnose_failure,
    simulate,
    solver_options,
)

__all__ = ["Final", "Quadrature", "SmoothMax", "Maximum", "Sensitivities", "sensitivities",
           "SENSITIVITY_DEFAULTS"]


def _expression(model, what, where):
    """SX expression in (model.x, model.z, model.p, model.t) of a name or builder."""
    if isinstance(what, str):
        return model.expression(what)  # raises ModelError with suggestions
    if callable(what):
        expr = ca.SX(what(model))
        if expr.numel() != 1:
            raise ModelError(f"{where}: the expression builder must return a scalar, "
                             f"got shape {expr.shape}")
        free = ca.symvar(expr)
        known = {s.element_hash() for v in (model.x, model.z, model.p) for s in ca.symvar(v)}
        known.add(model.t.element_hash())
        stray = [s.name() for s in free if s.element_hash() not in known]
        if stray:
            raise ModelError(f"{where}: the expression uses symbols that are not states, "
                             f"algebraic variables, parameters or time of model "
                             f"'{model.name}': {', '.join(stray[:5])}")
        return expr
    raise ModelError(f"{where}: expected a variable name or a callable (model) -> "
                     f"expression, got {what!r}")


def _fingerprint(model, what, expr):
    """Cache key of an output definition: the name, or the structure of the expression
    (its string is ambiguous: symbols of equally named sub-components print alike)."""
    if isinstance(what, str):
        return what
    f = ca.Function("key", [model.x, model.z, model.p, model.t], [expr])
    return f.serialize()


def _describe(what):
    return what if isinstance(what, str) else getattr(what, "__name__", "expr")


def _check_scale(scale, where):
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise ModelError(f"{where}: scale must be positive, got {scale}")
    return 1.0 if scale is None else float(scale)


class Final:
    """The value of a named quantity (or ``builder(model)``) at the final time.

    ``scale``: its typical magnitude (its unit, default 1): the adjoint is seeded with
    1/scale so that IDAS's absolute tolerance on the adjoint is a relative accuracy.
    """

    def __init__(self, name, label=None, scale=None):
        self.what = name
        self.label = label or f"final({_describe(name)})"
        self.scale = _check_scale(scale, "Final")

    def _expr(self, model):
        return _expression(model, self.what, f"Final({self.label})")

    def _key(self, model):
        return ("final", _fingerprint(model, self.what, self._expr(model)))


class Quadrature:
    """The time integral over the run of a named quantity, or of ``builder(model)``
    (an SX expression in model.x/z/p/t, unscaled), e.g. the energy a damper
    dissipates, ``lambda m: m.expression("d.f") * m.expression("d.v_rel")`` (J).
    Integrated by IDAS as a quadrature, so it costs no extra state.  ``scale`` as for
    :class:`Final` (unit of the integral)."""

    def __init__(self, what, label=None, scale=None):
        self.what = what
        self.label = label or f"integral({_describe(what)})"
        self.scale = _check_scale(scale, "Quadrature")

    def _expr(self, model):
        return _expression(model, self.what, f"Quadrature({self.label})")

    def _key(self, model):
        return ("quad", _fingerprint(model, self.what, self._expr(model)))


class SmoothMax:
    """A smooth, differentiable stand-in for the maximum over time of one or several
    signals (e.g. all coupler forces): the Kreisselmeier-Steinhauser (KS) aggregate
    over time and signals,

        KS = c + (1/rho) ln( (1/(n T)) * integral_t0^tf  sum_j exp(rho (y_j(t) - c)) dt ),

    with n signals, T = tf - t0, the integral an IDAS quadrature.  The plain maximum
    of a simulation is not differentiable where the peak moves to another signal or
    another time, and depends on the output grid; KS is smooth and grid-free.

    ``rho = sharpness / scale``: ``sharpness`` is dimensionless, ``scale`` (unit of
    the signals) defaults to max |y_j| of a plain reference simulation run on each
    call.  ``c`` (``reference``) only prevents overflow; KS does not depend on it
    mathematically.  It defaults to the maximum of the reference simulation and is
    a constant during differentiation, as rho is (an adjoint run whose c lies so far
    above the maximum that the quadrature underflows is rerun with c at the KS value:
    :data:`KS_MEAN_MIN`; its seed is 1/Q, Q the quadrature's value: :data:`KS_SEED_RATIO`).
    For an optimisation pass fixed
    ``scale`` (and ``reference``), or the objective changes definition between calls
    and the reference simulation is run each time.

    ``absolute=True`` aggregates +y_j and -y_j (2n signals, the cosh form): a smooth
    maximum of |y_j| that, unlike |y|, has no kink at y = 0.

    Error bound (M the true maximum over time and signals, derivation in
    docs/optimisation.md, section "Smooth maximum"):

    * KS <= M always (the mean of exp(rho y) never exceeds exp(rho M));
    * KS >= M - delta - (1/rho) ln(n T / tau(delta)) for every delta > 0, where
      tau(delta) is the time the peak signal spends above M - delta.  For a smooth
      interior peak of curvature a = |y''| this gives
      M - KS <= (1/rho) (1/2 + ln(n T sqrt(rho a) / 2)), and asymptotically
      M - KS ~ (1/rho) ln(n T / tau_eff), tau_eff = sqrt(2 pi / (rho a)).

    So the error is about (scale / sharpness) * ln(n T / tau_eff): a sharpness of 50
    to 200 gives a few per cent to a few per mille; larger values sharpen the
    quadrature's integrand and cost IDAS steps.
    """

    def __init__(self, names, sharpness=100.0, *, scale=None, reference=None,
                 absolute=False, over="time", label=None):
        if over != "time":
            raise ModelError(f"SmoothMax: over={over!r} is not supported; only 'time' "
                             "(with the listed signals) is")
        names = [names] if isinstance(names, str) or callable(names) else list(names)
        if not names:
            raise ModelError("SmoothMax: give at least one signal")
        if not (np.isfinite(sharpness) and sharpness > 0):
            raise ModelError(f"SmoothMax: sharpness must be positive, got {sharpness}")
        if scale is not None and not (np.isfinite(scale) and scale > 0):
            raise ModelError(f"SmoothMax: scale must be positive, got {scale}")
        self.names = names
        self.sharpness = float(sharpness)
        self.scale = None if scale is None else float(scale)
        self.reference = None if reference is None else float(reference)
        self.absolute = bool(absolute)
        kind = "ksmax_abs" if absolute else "ksmax"
        self.label = label or f"{kind}({','.join(_describe(n) for n in names)})"

    def _signals(self, model):
        ys = [_expression(model, n, f"SmoothMax({self.label})") for n in self.names]
        y = ca.vertcat(*ys)
        return ca.vertcat(y, -y) if self.absolute else y

    def _key(self, model):
        return ("ksmax", self.absolute,
                tuple(_fingerprint(model, n, _expression(model, n, self.label))
                      for n in self.names))

    def value_on(self, res):
        """The KS value of a plain run ``res`` (a Result), its quadrature by the trapezoid
        rule on the run's output grid, with ``scale`` and ``reference`` as
        :func:`sensitivities` takes them (the run's own when not given)."""
        Y = _signal_values(res.model, self, res)
        scale = self.scale if self.scale is not None else float(np.max(np.abs(Y))) or 1.0
        c = self.reference if self.reference is not None else float(np.max(Y))
        rho = self.sharpness / scale
        mean = np.trapezoid(np.exp(np.minimum(rho * (Y - c), 700.0)).sum(axis=0),
                            res.t) / (Y.shape[0] * (res.t[-1] - res.t[0]))
        return float(c + np.log(mean) / rho)


def _signal_values(model, spec, res):
    """(signals, times): the signals of a SmoothMax or Maximum ``spec`` on the run ``res``."""
    n = res.t.size

    def build():
        y = spec._signals(model)
        return ca.Function("signals", [model.x, model.z, model.p, model.t], [y]).map(n)

    f = model.function(("max-signals",) + spec._key(model) + (n,), build)
    return np.asarray(f(res.x, res.z, np.repeat(np.asarray(res.p)[:, None], n, axis=1),
                        res.t[None, :]))


class Maximum:
    """The true largest value over time (and over the listed signals) of one or several
    signals, e.g. all coupler forces, read on the output grid of a plain run and refined
    between the largest sample's neighbours (the run restarted there on a finer grid).

    Differentiated by Danskin's (envelope) theorem: where the maximiser (signal j*, time
    t*) is unique, d/dp max_t y(t, p) = d y_j*/dp at t* (t* held fixed: at an interior
    maximum dy/dt = 0, so the maximiser's own motion costs nothing to first order), i.e.
    the derivative of ``Final(y_j*)`` over [t0, t*]: forward sensitivities to t*, or the
    adjoint of the point functional y_j*(x(t*), p).  The value is that Final's (the run
    integrated to t*).  ``window=(T0, T1)`` (s) restricts the times.

    Where another local maximum (of any signal) lies within ``tie_tolerance`` of the
    maximum, a small change of a parameter can hand the maximum to it: the maximum has a
    kink there and the derivative returned is one-sided (that of the current maximiser);
    ``Sensitivities.maxima[label]["one_sided"]`` says so (docs/optimisation.md, "The true
    maximum").  ``absolute=True`` maximises |y_j| (signals +y_j and -y_j).

    ``tolerance_factor``: its sensitivities run at the caller's reltol and abstol times
    this (:data:`MAXIMUM_TOLERANCE_FACTOR`, 0.01), and t* is located on a plain run at
    those tolerances, not on the caller's ``reference``: at a sharp peak the adjoint's
    error follows the forward run's, and the derivative moves fast with t*
    (docs/optimisation.md, "Why the adjoint of a true maximum was off").  1 keeps the
    caller's tolerances and reference.
    """

    def __init__(self, names, *, absolute=False, window=None,
                 tie_tolerance=PEAK_TIE_TOLERANCE, label=None,
                 tolerance_factor=MAXIMUM_TOLERANCE_FACTOR):
        names = [names] if isinstance(names, str) or callable(names) else list(names)
        if not names:
            raise ModelError("Maximum: give at least one signal")
        if window is not None:
            a, b = (float(v) for v in window)
            if not (np.isfinite(a) and np.isfinite(b) and a < b):
                raise ModelError(f"Maximum: the window must be (T0, T1) with T0 < T1, "
                                 f"got {window}")
            window = (a, b)
        if not (np.isfinite(tie_tolerance) and tie_tolerance >= 0):
            raise ModelError(f"Maximum: tie_tolerance must be >= 0, got {tie_tolerance}")
        if not (np.isfinite(tolerance_factor) and 0 < tolerance_factor <= 1):
            raise ModelError(f"Maximum: tolerance_factor must be in (0, 1], got "
                             f"{tolerance_factor}")
        self.names = names
        self.absolute = bool(absolute)
        self.window = window
        self.tie_tolerance = float(tie_tolerance)
        self.tolerance_factor = float(tolerance_factor)
        kind = "max_abs" if absolute else "max"
        self.label = label or f"{kind}({','.join(_describe(n) for n in names)})"

    def _signals(self, model):
        ys = [_expression(model, n, f"Maximum({self.label})") for n in self.names]
        y = ca.vertcat(*ys)
        return ca.vertcat(y, -y) if self.absolute else y

    def _key(self, model):
        return ("max", self.absolute,
                tuple(_fingerprint(model, n, _expression(model, n, self.label))
                      for n in self.names))

    def signal_name(self, j):
        """The name of signal ``j`` (of 2n with ``absolute``: ``-name`` for n <= j)."""
        n = len(self.names)
        name = _describe(self.names[j % n])
        return f"-{name}" if j >= n else name

    def _final(self, j, scale):
        """``Final`` of signal ``j`` (sign included)."""
        n = len(self.names)
        what, sign = self.names[j % n], (-1.0 if j >= n else 1.0)
        where = f"Maximum({self.label})"

        def build(model):
            return sign * _expression(model, what, where)

        return Final(build if sign < 0 or callable(what) else what, label=self.label,
                     scale=scale)

    def peak(self, res):
        """Where the maximum of the plain run ``res`` lies: a dict with ``value`` (refined
        between grid points), ``time`` (s), ``signal`` (index) and ``signal_name``,
        ``grid_value`` and ``grid_time`` (the largest sample), ``second`` (the largest
        other local maximum in time of any signal: ``signal_name``, ``time``, ``value``,
        ``relative_gap`` to the maximum; None if there is none) and ``one_sided``
        (``relative_gap <= tie_tolerance``)."""
        Y = _signal_values(res.model, self, res)
        t = np.asarray(res.t, dtype=float)
        cols = (np.arange(t.size) if self.window is None else
                np.flatnonzero((t >= self.window[0]) & (t <= self.window[1])))
        if cols.size == 0:
            raise ModelError(f"Maximum({self.label}): no output time lies in the window "
                             f"{self.window[0]:g}:{self.window[1]:g} s")
        W = Y[:, cols]
        j, c = np.unravel_index(int(np.argmax(W)), W.shape)
        i = cols[c]
        t_star, value = (self._refined(res, j, i) if 0 < c < cols.size - 1
                         else (t[i], Y[j, i]))
        out = {"value": float(value), "time": float(t_star), "signal": int(j),
               "signal_name": self.signal_name(j), "grid_value": float(Y[j, i]),
               "grid_time": float(t[i]), "second": None, "one_sided": False}
        peaks = _local_maxima(W)
        peaks[j, c] = False
        if peaks.any():
            k, m = np.unravel_index(int(np.argmax(np.where(peaks, W, -np.inf))), W.shape)
            gap = (Y[j, i] - W[k, m]) / abs(Y[j, i]) if Y[j, i] else np.inf
            out["second"] = {"signal_name": self.signal_name(k), "time": float(t[cols[m]]),
                             "value": float(W[k, m]), "relative_gap": float(gap)}
            out["one_sided"] = bool(gap <= self.tie_tolerance)
        return out


    def _refined(self, res, j, i):
        """(time, value) of the maximum of signal ``j`` between the samples i-1 and i+1 of
        the run ``res``: the run restarted from its state at t[i-1] on a grid of
        :data:`PEAK_REFINE_POINTS`, then the parabola through its largest sample and
        neighbours (a stick-slip peak can be kink-like: a parabola through the coarse
        samples overshot one by 0.25 %)."""
        model = res.model
        t = np.linspace(res.t[i - 1], res.t[i + 1], PEAK_REFINE_POINTS)
        options = {k: v for k, v in res.options.items() if k != "step0"}
        fine = simulate(model, t, params=dict(zip(model.parameter_names, res.p.tolist())),
                        initial=dict(zip(model.state_names, res.x[:, i - 1].tolist())),
                        progress=False, **options)
        y = _signal_values(model, self, fine)[j]
        k = int(np.argmax(y))
        return _vertex(t, y, k) if 0 < k < t.size - 1 else (t[k], y[k])


def _vertex(t, y, i):
    """(time, value) of the vertex of the parabola through samples i-1, i, i+1 of y (a
    grid maximum), kept between the neighbours."""
    ts = t[i - 1:i + 2] - t[i]
    a, b, c = np.polyfit(ts, y[i - 1:i + 2], 2)
    if not a < 0:
        return t[i], y[i]
    tv = float(np.clip(-b / (2 * a), ts[0], ts[2]))
    return t[i] + tv, float(np.polyval([a, b, c], tv))


def _local_maxima(W):
    """Mask of the local maxima in time (along axis 1) of each row of ``W``, the ends
    included (the right end of a plateau counts)."""
    mask = np.ones(W.shape, dtype=bool)
    mask[:, 1:] &= W[:, 1:] >= W[:, :-1]
    mask[:, :-1] &= W[:, :-1] > W[:, 1:]
    return mask


_OUTPUTS = (Final, Quadrature, SmoothMax, Maximum)


def _as_outputs(outputs):
    if isinstance(outputs, (str,) + _OUTPUTS) or callable(outputs):
        outputs = [outputs]
    specs = []
    for o in outputs:
        if isinstance(o, str):
            o = Final(o)
        if not isinstance(o, _OUTPUTS):
            raise ModelError(f"sensitivities(): an output must be Final, Quadrature, "
                             f"SmoothMax, Maximum or a variable name, got {o!r}")
        specs.append(o)
    if not specs:
        raise ModelError("sensitivities(): give at least one output")
    labels = [o.label for o in specs]
    dup = {lab for lab in labels if labels.count(lab) > 1}
    if dup:
        raise ModelError(f"sensitivities(): duplicate output labels {sorted(dup)}; "
                         "pass label=... to tell them apart")
    return specs


class Sensitivities:
    """Output values and their Jacobian with respect to the selected parameters.

    ``values`` (ny,), ``jacobian`` (ny, nparams): d output / d param in SI units, or
    d ln y / d ln p when ``normalised``.  ``res[output, param]``, ``res.value(output)``
    and ``res.gradient(output)`` (dict param -> derivative) look them up by name.
    ``references`` holds, per SmoothMax, the (c, rho) held constant; ``maxima``, per
    Maximum, where its maximum lies (:meth:`Maximum.peak`); ``stats`` IDAS's step counts
    (``nstepsB``: the backward problem); ``wall_time`` excludes building.
    """

    def __init__(self, outputs, params, values, jacobian, *, normalised, method,
                 references, wall_time, build_time, stats, maxima=None):
        self.maxima = {} if maxima is None else maxima
        self.outputs = outputs
        self.params = params
        self.values = values
        self.jacobian = jacobian
        self.normalised = normalised
        self.method = method
        self.references = references
        self.wall_time = wall_time
        self.build_time = build_time
        self.stats = stats

    def _row(self, output):
        try:
            return self.outputs.index(output)
        except ValueError:
            raise ModelError(f"no output '{output}'; outputs are {self.outputs}") from None

    def _col(self, param):
        try:
            return self.params.index(param)
        except ValueError:
            raise ModelError(f"no parameter '{param}' was differentiated; "
                             f"they are {self.params}") from None

    def value(self, output):
        return float(self.values[self._row(output)])

    def gradient(self, output):
        row = self.jacobian[self._row(output)]
        return dict(zip(self.params, row.tolist()))

    def __getitem__(self, key):
        output, param = key
        return float(self.jacobian[self._row(output), self._col(param)])

    def to_dict(self):
        return {o: {"value": float(v), "d": self.gradient(o)}
                for o, v in zip(self.outputs, self.values)}

    def __repr__(self):
        kind = "d ln y/d ln p" if self.normalised else "dy/dp"
        return (f"Sensitivities({len(self.outputs)} outputs x {len(self.params)} parameters, "
                f"{kind}, {self.method}, {self.wall_time:.3f} s)")


def _selection(model, params):
    if isinstance(params, str):
        params = [params]
    params = list(params)
    if not params:
        raise ModelError("sensitivities(): give at least one parameter to differentiate")
    idx = [model.parameter_index(n) for n in params]  # raises with suggestions
    dup = {n for n in params if params.count(n) > 1}
    if dup:
        raise ModelError(f"sensitivities(): parameters listed twice: {sorted(dup)}")
    return params, idx


class _Plan:
    """What one cache entry holds: the integrator(s) and the helpers of the outputs."""


def _oracle(model, d, pnom, n_extra, method, codegen):
    """``(oracle, info)``: the DAE of the sensitivity integrator, compiled
    (:func:`ltdmodel.codegen.library.sensitivity_dae_function`: the simulation's kernels and
    CasADi-generated directional derivatives) when ``codegen`` allows it and the compiler
    works, else the SX dict ``d`` for the virtual machine; logged as simulate's choice."""
    from ltdmodel.codegen import library as cgmod
    from ltdmodel.solvers.simulate import log, use_codegen, vm_reason

    cg = use_codegen(model, codegen)
    if cg is None:
        why = vm_reason(codegen)
        log.info("model '%s': sensitivities on the SX virtual machine (%s)", model.name, why)
        return d, {"backend": "SX VM", "backend_reason": why}
    if cg != {"layout": "grouped"}:
        why = f"compiled sensitivities use the default grouped layout, not {cg}"
        log.info("model '%s': sensitivities on the SX virtual machine (%s)", model.name, why)
        return d, {"backend": "SX VM", "backend_reason": why}
    quad = (ca.Function("quad", [d["x"], d["z"], d["p"], d["t"]], [d["quad"]])
            if "quad" in d else None)
    try:
        f, why = cgmod.sensitivity_dae_function(model, quad, pnom, n_extra, method)
    except RuntimeError as err:
        f, why = None, f"code generation failed: {str(err).splitlines()[-1][:200]}"
    if f is None:
        log.warning("model '%s': sensitivities fall back to the SX virtual machine: %s",
                    model.name, why)
        return d, {"backend": "SX VM", "backend_reason": why}
    log.info("model '%s': sensitivities on compiled C (%s)", model.name, why)
    return f, {"backend": "C grouped", "backend_reason": why}


def _build(model, specs, idx, method, t0, tf, opts, codegen=None):
    """Integrator with built-in sensitivities (``nfwd`` directions or ``nadj`` adjoints:
    the values and derivatives come out of one call) and the functions of the finals."""
    dae = model.dae()
    xs = dae["x"]
    nom = ca.DM(model.state_nominal)
    T = tf - t0

    def scaled(expr):
        return ca.substitute(expr, model.x, xs * nom) if model.nx else expr

    plan = _Plan()
    quads, extras, finals = [], [], []
    # per output: ("final", k) | ("quad", k) | ("ks", k, extra index, divisor of the
    # quadrature's value that gives the mean)
    plan.kinds = []
    for o in specs:
        if isinstance(o, Final):
            plan.kinds.append(("final", len(finals)))
            finals.append(o._expr(model))
        elif isinstance(o, Quadrature):
            plan.kinds.append(("quad", len(quads)))
            quads.append(scaled(o._expr(model)))
        else:
            y = scaled(o._signals(model))
            c, rho = ca.SX.sym(f"c{len(extras)}"), ca.SX.sym(f"rho{len(extras)}")
            # forward: the mean over signals and time of exp(rho (y - c)), in (0, ~1];
            # adjoint: its integral over time of the sum over signals, n T times larger
            # (about exp(rho (KS - c)) n T: with the mean, ~1e-5 for the full train with c
            # at the peak, the backward states that carry its gradient sat near abstol)
            nT = y.numel() * T
            plan.kinds.append(("ks", len(quads), len(extras),
                               1.0 if method == "forward" else nT))
            extras += [c, rho]
            q = ca.sum1(ca.exp(rho * (y - c)))
            quads.append(q / nT if method == "forward" else q)
    plan.nq, plan.nextra = len(quads), len(extras)
    # IDAS sees p / pnom (pnom: |default value|, or 1): its backward quadratures, the
    # adjoint d y / d p, then have the magnitude of d y / d ln p and abstol a meaning
    pnom = np.abs(model.parameter_vector())
    plan.pnom = np.where(pnom > 0, pnom, 1.0)
    ph = ca.SX.sym("p_scaled", model.np)
    d = dict(dae, p=ca.vertcat(ph, *extras))
    if quads:
        d["quad"] = ca.vertcat(*quads)
    for k in ("ode", "alg", "quad"):
        if k in d and model.np:
            d[k] = ca.substitute(d[k], dae["p"], ph * ca.DM(plan.pnom))
    ny, nsel = len(specs), len(idx)
    extra = {"nfwd": nsel} if method == "forward" else {"nadj": ny}
    oracle, plan.info = _oracle(model, d, plan.pnom, len(extras), method, codegen)
    if method == "forward" and oracle is not d:
        # IDAS's second-order correction of the augmented Newton matrix needs second
        # derivatives, which the compiled library does not carry
        extra["second_order_correction"] = False
    opts = dict(opts)
    fsens_abstol = opts.pop("fsens_abstol", None)
    if method == "forward" and fsens_abstol is not None:
        extra["abstolv"] = _direction_tolerances(model, nsel, opts, fsens_abstol)
    plan.F = ca.integrator(f"{model.name}_sens", "idas", oracle, float(t0), [float(tf)],
                           dict(opts, **extra))
    plan.F0 = None
    plan.finals = None
    if finals:
        g = ca.vertcat(*finals)
        xz = ca.vertcat(model.x, model.z)
        psel = ca.vertcat(*[model.p[i] for i in idx])
        gx, gz = ca.jacobian(g, model.x), ca.jacobian(g, model.z)
        plan.finals = ca.Function("finals", [model.x, model.z, model.p, model.t],
                                  [g, gx, gz, ca.jacobian(g, psel)])
        # a final linear in (x, z) gives its adjoint seed before the run
        plan.linear = not (ca.depends_on(gx, xz) or ca.depends_on(gz, xz))
        if method == "adjoint" and not plan.linear:
            plan.F0 = ca.integrator(f"{model.name}_sens0", "idas", oracle, float(t0),
                                    [float(tf)], opts)
    return plan


def _direction_tolerances(model, nsel, opts, fsens_abstol):
    """IDAS's absolute tolerances of the augmented forward DAE, ``[x, dx/dp_1, ...]`` then
    ``[z, dz/dp_1, ...]``: the DAE's own for its states, ``fsens_abstol`` for the
    directions (d (x / nominal) / d ln p, of the order of the scaled states).  CasADi 3.8
    integrates the directions as ordinary states, so its own ``fsens_err_con`` and
    ``sensitivity_method`` change nothing (docs/optimisation.md, measured)."""
    n = model.nx + model.nz
    own = np.broadcast_to(np.asarray(opts.get("abstolv", opts["abstol"]), dtype=float), n)
    return tuple(np.concatenate([own[:model.nx], np.full(nsel * model.nx, fsens_abstol),
                                 own[model.nx:], np.full(nsel * model.nz, fsens_abstol)]))


def _cols(value, rows, cols):
    """A CasADi output as a (rows, cols) array, also when it is empty."""
    return np.asarray(value, dtype=float).reshape(rows, cols)


def _run(model, plan, specs, idx, method, xs0, z0, p, ext, scales, tf, qseed, dx0):
    """Values (ny,), Jacobian (ny, nsel), IDAS's counters and the value of each output's
    quadrature (NaN for a Final).  ``qseed`` (ny,): the expected value of each
    SmoothMax's quadrature (1 for the others), by which the adjoint's seed is divided;
    ``dx0`` (nx, nsel): d x(t0) / d p of the selected parameters (zeros: a fixed start)."""
    nom = model.state_nominal
    nx, nz, nsel, ny = model.nx, model.nz, len(idx), len(specs)
    p_int = np.concatenate([p / plan.pnom, ext])
    fin = plan.finals
    Y, J = np.empty(ny), np.zeros((ny, nsel))
    if method == "forward":
        s = np.where(p[idx] != 0.0, np.abs(p[idx]), 1.0)  # directions d/d ln p
        P = np.zeros((p_int.size, 1 + nsel))
        P[:, 0] = p_int
        P[idx, 1 + np.arange(nsel)] = s / plan.pnom[idx]
        X0 = np.zeros((nx, 1 + nsel))
        X0[:, 0] = xs0
        X0[:, 1:] = dx0 * s[None, :] / nom[:, None]  # the start's own d/d ln p
        Z0 = np.zeros((nz, 1 + nsel))
        Z0[:, 0] = z0
        out = plan.F(x0=X0, z0=Z0, p=P)
        xf, zf, qf = (_cols(out[k], n, 1 + nsel) for k, n in
                      (("xf", nx), ("zf", nz), ("qf", plan.nq)))
        dxf = xf[:, 1:] * nom[:, None] / s[None, :]
        dzf, dqf = zf[:, 1:] / s[None, :], qf[:, 1:] / s[None, :]
        x_end, z_end, q_end = xf[:, 0] * nom, zf[:, 0], qf[:, 0]
        if fin is not None:
            g, gx, gz, gp = (np.asarray(v) for v in fin(x_end, z_end, p, tf))
            g = g.ravel()
        for i, k in enumerate(plan.kinds):
            if k[0] == "final":
                j = k[1]
                Y[i] = g[j]
                J[i] = gx[j] @ dxf + (gz[j] @ dzf if nz else 0.0) + gp[j]
            elif k[0] == "quad":
                Y[i], J[i] = q_end[k[1]], dqf[k[1]]
            else:
                c, rho = ext[k[2]], ext[k[2] + 1]
                Y[i] = c + np.log(q_end[k[1]]) / rho
                J[i] = dqf[k[1]] / (rho * q_end[k[1]])
    else:
        if fin is not None:  # seeds of the finals: their gradient in (x, z) at tf
            if plan.F0 is not None:
                o0 = plan.F0(x0=xs0, z0=z0, p=p_int)
                xa, za = _cols(o0["xf"], nx, 1)[:, 0] * nom, _cols(o0["zf"], nz, 1)[:, 0]
            else:
                xa, za = xs0 * nom, z0
            _, gx, gz, _ = (np.asarray(v) for v in fin(xa, za, p, tf))
        # seed each output by 1/scale (a relative accuracy) and a SmoothMax's quadrature
        # Q also by 1/Q: the backward states then carry d(KS/scale)/dx, whatever Q is
        w = 1.0 / (np.asarray(scales) * qseed)
        AX, AZ, AQ = np.zeros((nx, ny)), np.zeros((nz, ny)), np.zeros((plan.nq, ny))
        for i, k in enumerate(plan.kinds):
            if k[0] == "final":
                AX[:, i] = w[i] * gx[k[1]] * nom
                if nz:
                    AZ[:, i] = w[i] * gz[k[1]]
            else:
                AQ[k[1], i] = w[i]
        out = plan.F(x0=xs0, z0=z0, p=p_int, adj_xf=AX, adj_zf=AZ, adj_qf=AQ)
        adj = (_cols(out["adj_p"], p_int.size, ny)[idx].T / w[:, None]
               / plan.pnom[idx][None, :])
        # the start's own dependence on p: d y / d x(t0) . d x(t0) / d p
        adj += (_cols(out["adj_x0"], nx, ny).T / w[:, None] / nom[None, :]) @ dx0
        x_end = _cols(out["xf"], nx, 1)[:, 0] * nom
        z_end = _cols(out["zf"], nz, 1)[:, 0]
        q_end = _cols(out["qf"], plan.nq, 1)[:, 0]
        if fin is not None:
            g, _, _, gp = (np.asarray(v) for v in fin(x_end, z_end, p, tf))
            g = g.ravel()
        for i, k in enumerate(plan.kinds):
            if k[0] == "final":
                Y[i], J[i] = g[k[1]], adj[i] + gp[k[1]]
            elif k[0] == "quad":
                Y[i], J[i] = q_end[k[1]], adj[i]
            else:
                c, rho = ext[k[2]], ext[k[2] + 1]
                Y[i] = c + np.log(q_end[k[1]] / k[3]) / rho
                J[i] = adj[i] / (rho * q_end[k[1]])
    st = plan.F.stats()
    stats = {k: int(st[k]) for k in ("nsteps", "nstepsB", "netfails", "netfailsB")
             if k in st}
    qval = np.array([q_end[k[1]] if k[0] == "ks" else np.nan for k in plan.kinds])
    return Y, J, stats, qval


def _references(model, specs, t, p, initial, options, codegen=None):
    """``(refs, quads)``: (c, rho) of each SmoothMax, and the value its adjoint's
    quadrature (the integral of the sum over signals of exp(rho (y - c))) has on the
    reference simulation's grid (None where no reference simulation ran); runs one plain
    simulation if some SmoothMax lacks its reference or scale."""
    out, quads = {}, {}
    need = [o for o in specs if isinstance(o, SmoothMax)
            and (o.reference is None or o.scale is None)]
    res = None
    if need:
        grid = t if t.size > 2 else np.linspace(t[0], t[-1], 401)
        values = dict(zip(model.parameter_names, p.tolist()))
        res = simulate(model, grid, params=values, initial=initial, progress=False,
                       codegen=codegen, **options)
    for o in specs:
        if not isinstance(o, SmoothMax):
            continue
        quads[o.label] = None
        if o.reference is None or o.scale is None:
            Y = _signal_values(model, o, res)
            scale = o.scale if o.scale is not None else float(np.max(np.abs(Y))) or 1.0
            c = o.reference if o.reference is not None else float(np.max(Y))
            q = np.trapezoid(np.exp(np.minimum(o.sharpness / scale * (Y - c), 700.0)
                                    ).sum(axis=0), res.t)
            quads[o.label] = float(q) if np.isfinite(q) and q > 0 else None
        else:
            scale, c = o.scale, o.reference
        out[o.label] = (c, o.sharpness / scale)
    return out, quads


def _underflowed(specs, Y, ext):
    """``[(index into ext, new c)]`` for each SmoothMax whose quadrature mean
    exp(rho (KS - c)) is below :data:`KS_MEAN_MIN`: its reference c lies far above the
    maximum; the KS value is the better c."""
    out, k = [], 0
    for o, y in zip(specs, Y):
        if isinstance(o, SmoothMax):
            c, rho = ext[k], ext[k + 1]
            if np.isfinite(y) and rho * (y - c) < np.log(KS_MEAN_MIN):
                out.append((k, float(y)))
            k += 2
    return out


def sensitivities(model, t, outputs, params, *, values=None, initial=None, method="auto",
                  normalised=False, codegen=None, reference=None, **options):
    """Values of scalar ``outputs`` of a run over ``t`` and their derivatives with
    respect to the parameters named in ``params``, through IDAS.

    ``t``: times (s); ``t[0]`` is the start and ``t[-1]`` the final time.  The
    derivatives use only these two; the whole grid serves the reference simulation
    of a :class:`SmoothMax` (401 points if ``t`` has only two).
    ``outputs``: :class:`Final`, :class:`Quadrature`, :class:`SmoothMax`,
    :class:`Maximum` or a name (read as ``Final(name)``), or a list of them.  A Maximum
    is located on a plain run over ``t`` at its tightened tolerances (the caller's
    times its ``tolerance_factor``; ``reference``, a Result at the same values and start
    and on the grid to use, serves as that run only with ``tolerance_factor=1``) and
    differentiated as its maximising signal's Final over [t[0], t*] at those tolerances
    (one more integration each).
    ``values``: name -> value (SI) for any parameter; ``initial``: state -> value, or a
    callable ``values -> {state: value}`` for a start that depends on the parameters
    (a train's equilibrium start, ``Train.equilibrium_start``): the derivatives then
    include the start's own (by central differences of the callable, relative step
    :data:`START_STEP`), as plain runs that recompute the start have them.
    ``method``: "forward" (one sensitivity DAE per parameter), "adjoint" (one backward
    DAE per output, checkpointed) or "auto" (forward when there are no more
    parameters than outputs).  ``normalised``: return d ln y / d ln p.
    ``options`` go to IDAS (:data:`ltdmodel.solvers.simulate.DEFAULTS` and
    :data:`SENSITIVITY_DEFAULTS`), e.g. ``reltol``, ``steps_per_checkpoint``,
    ``interpolation_type``; ``fsens_abstol``: the absolute tolerance of the forward
    directions (default: the states' ``abstol``).  ``codegen``: as for
    :func:`ltdmodel.solvers.simulate.simulate`;
    by default the sensitivity DAE is compiled (the simulation's kernels and
    CasADi-generated derivatives), the virtual machine the fallback, and
    ``stats["backend"]`` says which ran.  The adjoint uses the forward run's tolerances; on a
    200-mass chain the defaults gave errors of 8e-4 of the largest derivative,
    ``reltol=1e-8, abstol=1e-12`` gave 2e-6 (docs/optimisation.md).

    The CasADi function is cached on the model under the output definitions, the
    parameter selection, the method, t[0], t[-1] and the options: calls with new
    parameter values rebuild nothing.  Returns :class:`Sensitivities`.
    """
    specs = _as_outputs(outputs)
    names, idx = _selection(model, params)
    t = np.asarray(t, dtype=float).ravel()
    method = _checked_method(t, method, idx, specs, model)
    if any(isinstance(o, Maximum) for o in specs):
        return _with_maxima(model, t, specs, params, method, normalised, reference,
                            dict(values=values, initial=initial, codegen=codegen, **options))
    options = dict(options)
    fsens_abstol = options.pop("fsens_abstol", None)  # not an option of simulate()
    opts = solver_options(model, dict(SENSITIVITY_DEFAULTS, **options))
    if fsens_abstol is not None:
        opts["fsens_abstol"] = float(fsens_abstol)
    if method == "adjoint" and backward_order_limited(model):
        opts["max_multistep_order"] = _adjoint_order(model, options)
    t0, tf = float(t[0]), float(t[-1])
    def planned(opts):
        key = ("sensitivities", tuple(o._key(model) for o in specs), tuple(idx), method, t0,
               tf, tuple(sorted((k, repr(v)) for k, v in opts.items())), repr(codegen))
        return model.function(key, lambda: _build(model, specs, idx, method, t0, tf, opts,
                                                  codegen))

    tb = _time.perf_counter()
    plan = planned(opts)
    build_time = _time.perf_counter() - tb

    p = model.parameter_vector(values)
    start = initial if callable(initial) else None
    if start is not None:
        initial = _start_values(model, start, p, "sensitivities(): initial")
    x0 = model.state_vector(initial)
    z0 = model.alg_start.copy()
    check_initial(model, x0, z0, p, t0, initial)
    dx0 = (_start_jacobian(model, start, p, idx) if start is not None
           else np.zeros((model.nx, len(idx))))
    tw = _time.perf_counter()
    refs, quads = _references(model, specs, t, p, initial, options, codegen)
    ext = [v for o in specs if isinstance(o, SmoothMax) for v in refs[o.label]]
    scales = [o.sharpness if isinstance(o, SmoothMax) else o.scale for o in specs]
    qseed = np.array([(quads[o.label] or 1.0) if isinstance(o, SmoothMax) else 1.0
                      for o in specs])
    xs0 = x0 / model.state_nominal
    with NanWarnings(model) as nan:
        try:
            def run(plan):
                return _run(model, plan, specs, idx, method, xs0, z0, p,
                            np.asarray(ext, dtype=float), scales, tf, qseed, dx0)

            Y, J, stats, plan = _run_and_retry(run, plan, planned, opts, options, specs,
                                               method, ext, qseed, refs)
        except RuntimeError as err:  # IDAS failed: name the time reached, as simulate() does
            raise diagnose_failure(model, t, xs0, z0, p, options, err, nan) from None
    wall = _time.perf_counter() - tw
    if method == "adjoint" and any(isinstance(o, SmoothMax) for o in specs):
        _check_resolution(model, stats)
    if normalised:
        with np.errstate(divide="ignore", invalid="ignore"):
            J = J * p[idx][None, :] / Y[:, None]
    return Sensitivities([o.label for o in specs], names, Y, J, normalised=normalised,
                         method=method, references=refs, wall_time=wall,
                         build_time=build_time, stats=dict(stats, **plan.info))


def backward_order_limited(model):
    """The BDF order the model's solver defaults hold its runs to, when its backward (adjoint)
    problem would not keep it: CasADi's IDAS interface sets the maximum order of the forward
    problem only (its ``resetB`` calls no ``IDASetMaxOrdB``), so the adjoint of a model that
    needs a low order (a train with the pneumatic brake, whose pipe rings at orders 3-5)
    runs at orders up to 5.  None when the model sets no order below IDAS's 5."""
    order = (getattr(model, "solver_defaults", None) or {}).get("max_multistep_order")
    return order if order is not None and order < 5 else None


def _adjoint_order(model, options):
    """The BDF order limit of an adjoint's forward run on an order-limited model: IDAS's
    own 5, as its backward run has (a forward run at order 2 under CasADi's adjoint
    crashed the process, a segmentation fault, on a small pneumatic train:
    tests/components/test_pneumatic_brake.py); a lower order asked for is an error."""
    given = options.get("max_multistep_order")
    if given is not None and given < 5:
        raise ModelError(
            f"sensitivities(): method='adjoint' with max_multistep_order={given}: CasADi's "
            "adjoint runs its backward problem at orders up to 5 and crashed with the "
            "forward run at a lower order; use method='forward' to keep the order")
    return 5


def _checked_method(t, method, idx, specs, model=None):
    """The method :func:`sensitivities` uses ("auto" resolved), after checking ``t``:
    forward for no more parameters than outputs, or for a model whose order limit the
    adjoint's backward problem would lose (:func:`backward_order_limited`), else adjoint."""
    if t.size < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise ModelError("sensitivities(): t must hold at least two finite, increasing times")
    limited = backward_order_limited(model) if model is not None else None
    if method == "auto":
        method = "forward" if len(idx) <= len(specs) or limited else "adjoint"
    if method not in ("forward", "adjoint"):
        raise ModelError(f"sensitivities(): method must be 'auto', 'forward' or 'adjoint', "
                         f"got {method!r}")
    if method == "adjoint" and limited:
        warnings.warn(
            f"sensitivities(): model '{model.name}' integrates at BDF order <= {limited} (its "
            "solver defaults), which CasADi's IDAS interface does not pass to the adjoint's "
            "backward run: the adjoint runs forward and backward at orders up to 5 and may "
            "take many times the forward method's steps (method='forward' keeps the order)",
            RuntimeWarning, stacklevel=3)
    return method


def _run_and_retry(run, plan, planned, opts, options, specs, method, ext, qseed, refs):
    """``run(plan)`` (values, Jacobian, stats, quadrature values), once more where the
    adjoint's KS outputs need it: with the reference ``c`` moved to the KS value found
    and/or the quadrature's seed rescaled (``ext``, ``qseed`` and ``refs`` are updated in
    place), then with a checkpoint every few forward steps if the backward run stepped
    over a KS integrand's peak.  Returns (Y, J, stats, the plan that ran)."""
    Y, J, stats, qval = run(plan)
    moved = _underflowed(specs, Y, ext) if method == "adjoint" else []
    reseed = _underseeded(qval, qseed) if method == "adjoint" else []
    if moved or reseed:  # once more, with c at the KS value found and/or the
        # seed of the quadrature value found (KS depends on neither)
        ks = [o.label for o in specs if isinstance(o, SmoothMax)]
        for i in reseed:
            qseed[i] = qval[i]
        for k, value in moved:
            i = _ks_row(specs, k)
            c, rho = ext[k], ext[k + 1]
            qseed[i] = qval[i] * np.exp(rho * (c - value))  # Q at the new c
            ext[k] = value
            refs[ks[k // 2]] = (value, rho)
        Y, J, stats, qval = run(plan)
        if moved:
            stats["ks_reference_moved"] = len(moved)
        if reseed:
            stats["ks_seed_rescaled"] = len(reseed)
    if (method == "adjoint" and "steps_per_checkpoint" not in options
            and any(isinstance(o, SmoothMax) for o in specs)
            and not _resolved(stats)):
        # the backward run stepped over the KS integrand's peak: with a checkpoint
        # every few forward steps it stops where the forward run resolved it
        plan = planned(dict(opts, steps_per_checkpoint=RETRY_STEPS_PER_CHECKPOINT))
        before = stats
        Y, J, stats, qval = run(plan)
        stats.update({k: v for k, v in before.items() if k.startswith("ks_")})
        stats["checkpoints_retried"] = RETRY_STEPS_PER_CHECKPOINT
        stats["nstepsB_first"] = before.get("nstepsB", 0)
    return Y, J, stats, plan


def _with_maxima(model, t, specs, params, method, normalised, reference, kw):
    """:func:`sensitivities` of outputs among which are Maximum: each its maximiser's
    Final over [t[0], t*] (Danskin), the others in one call; the rows put together.
    A Maximum's Final runs at its tightened tolerances (:class:`Maximum`'s
    ``tolerance_factor``) and its t* is located on a plain run at the same tolerances on
    ``reference``'s grid (``reference`` itself serves a factor of 1)."""
    names, idx = _selection(model, params)
    options = {k: v for k, v in kw.items() if k not in ("values", "initial", "codegen")}
    grid = (reference.t if reference is not None else
            t if t.size > 2 else np.linspace(t[0], t[-1], 401))
    located = {}  # tolerance factor -> the plain run on which the maxima are located

    def plain_run(factor):
        if factor not in located:
            tight = tightened(options, factor)
            if reference is not None and tight == options:
                located[factor] = reference
            else:
                p = model.parameter_vector(kw["values"])
                initial = kw["initial"]
                if callable(initial):
                    initial = _start_values(model, initial, p, "sensitivities(): initial")
                located[factor] = simulate(
                    model, grid, params=dict(zip(model.parameter_names, p.tolist())),
                    initial=initial, progress=False, codegen=kw["codegen"], **tight)
        return located[factor]

    t0 = float(t[0])
    rows, maxima, stats, refs = {}, {}, {}, {}
    wall = build = 0.0

    def add(r):
        nonlocal wall, build
        wall, build = wall + r.wall_time, build + r.build_time
        for k, v in r.stats.items():
            stats[k] = stats.get(k, 0) + v if isinstance(v, int) and not isinstance(
                v, bool) else v
        for i, label in enumerate(r.outputs):
            rows[label] = (r.values[i], r.jacobian[i])

    rest = [o for o in specs if not isinstance(o, Maximum)]
    if rest:
        r = sensitivities(model, t, rest, names, method=method, **kw)
        refs = r.references
        add(r)
    for o in specs:
        if isinstance(o, Maximum):
            pk = maxima[o.label] = o.peak(plain_run(o.tolerance_factor))
            # a maximum at the start is the start's value: IDAS needs an interval
            t_star = max(pk["time"], t0 + 1e-9 * (t[-1] - t0))
            final = o._final(pk["signal"], abs(pk["value"]) or 1.0)
            tight = tightened(options, o.tolerance_factor)
            add(sensitivities(model, [t0, t_star], final, names, method=method,
                              **dict(kw, **tight)))
            pk["reltol"] = float(tight.get("reltol", SOLVER_DEFAULTS["reltol"]))
            pk["abstol"] = float(tight.get("abstol", SOLVER_DEFAULTS["abstol"]))
    Y = np.array([rows[o.label][0] for o in specs])
    J = np.array([rows[o.label][1] for o in specs]).reshape(len(specs), len(idx))
    if normalised:
        p = model.parameter_vector(kw["values"])
        with np.errstate(divide="ignore", invalid="ignore"):
            J = J * p[idx][None, :] / Y[:, None]
    return Sensitivities([o.label for o in specs], names, Y, J, normalised=normalised,
                         method=method, references=refs, wall_time=wall, build_time=build,
                         stats=stats, maxima=maxima)


def tightened(options, factor):
    """IDAS ``options`` of a Maximum's runs: reltol and abstol (and ``abstolv``) times
    ``factor``, reltol not below :data:`MAXIMUM_RELTOL_MIN`, and the step budget times
    :data:`MAXIMUM_STEP_BUDGET_FACTOR`; ``options`` itself when nothing tightens."""
    reltol = float(options.get("reltol", SOLVER_DEFAULTS["reltol"]))
    ratio = min(1.0, max(factor, MAXIMUM_RELTOL_MIN / reltol))
    if ratio >= 1.0:
        return dict(options)
    steps = options.get("max_num_steps", SOLVER_DEFAULTS["max_num_steps"])
    out = dict(options, reltol=reltol * ratio,
               abstol=float(options.get("abstol", SOLVER_DEFAULTS["abstol"])) * ratio,
               max_num_steps=int(steps * MAXIMUM_STEP_BUDGET_FACTOR))
    if "abstolv" in options:
        out["abstolv"] = tuple(float(a) * ratio for a in np.ravel(options["abstolv"]))
    return out


def _resolved(stats):
    """Whether the backward run took at least :data:`ADJOINT_STEP_FRACTION` of the
    forward run's steps (fewer: it stepped over the KS integrand's peak)."""
    return stats.get("nstepsB", 0) >= ADJOINT_STEP_FRACTION * stats.get("nsteps", 0)


def _check_resolution(model, stats):
    """``stats["adjoint_resolved"]``, and a logged warning when the backward run (after
    the retry with :data:`RETRY_STEPS_PER_CHECKPOINT`) is still not resolved
    (docs/optimisation.md, "Why the adjoint was wrong on a user's train")."""
    from ltdmodel.solvers.simulate import log

    back, fwd = stats.get("nstepsB", 0), stats.get("nsteps", 0)
    stats["adjoint_resolved"] = bool(_resolved(stats))
    if not stats["adjoint_resolved"]:
        log.warning("model '%s': the adjoint took %d backward steps against %d forward: "
                    "its smooth-maximum gradient is not resolved; use tighter tolerances "
                    "(reltol 1e-6, abstol 1e-8) or method='forward'", model.name, back, fwd)


def _ks_row(specs, k):
    """The output index of the SmoothMax whose (c, rho) start at ``ext[k]``."""
    n = 0
    for i, o in enumerate(specs):
        if isinstance(o, SmoothMax):
            if n == k:
                return i
            n += 2
    raise IndexError(k)


def _underseeded(qval, qseed):
    """Output indices of the SmoothMaxes whose adjoint was seeded for a quadrature more
    than :data:`KS_SEED_RATIO` times larger than the run's: the backward states carrying
    its gradient were that much smaller than d(KS/scale)/dx, down towards abstol."""
    return [i for i, (q, e) in enumerate(zip(qval, qseed))
            if np.isfinite(q) and q > 0 and q * KS_SEED_RATIO < e]


def _start_values(model, start, p, where):
    """The start ``start(values)`` returns (state name -> value) for the parameter
    vector ``p``."""
    values = dict(zip(model.parameter_names, p.tolist()))
    out = start(values)
    if not isinstance(out, dict):
        raise ModelError(f"{where}: a callable start must return a dict state -> value, "
                         f"got {type(out).__name__}")
    return out


def _start_jacobian(model, start, p, idx):
    """d x(t0) / d p of the selected parameters (nx, nsel) for a start that is a
    function of the parameters: central differences of ``start`` (relative step
    :data:`START_STEP`; a start solved by Newton to round-off, such as a train's
    equilibrium start, is smooth in p)."""
    D = np.zeros((model.nx, len(idx)))
    for j, i in enumerate(idx):
        h = START_STEP * (abs(p[i]) if p[i] != 0.0 else 1.0)
        pp, pm = p.copy(), p.copy()
        pp[i] += h
        pm[i] -= h
        xp = model.state_vector(_start_values(model, start, pp, "sensitivities(): initial"))
        xm = model.state_vector(_start_values(model, start, pm, "sensitivities(): initial"))
        D[:, j] = (xp - xm) / (2 * h)
    return D
