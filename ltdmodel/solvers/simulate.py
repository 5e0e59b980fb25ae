"""simulate(): integrate a compiled Model with SUNDIALS IDAS through CasADi.

IDAS's own initialisation (calc_ic) corrects only the algebraic variables and the
state derivatives; the differential states are taken as given.  So the user's
initial values are checked here: unknown names, values given for quantities the
states already determine, and non-finite residuals are reported by name before
IDAS starts.  On failure, the run is repeated interval by interval to find the last
output time reached and the state there.

The trajectory does not depend on the output grid.  IDAS interpolates its output
times; only its first step size comes from them (0.001 of the first output interval
by default), and in a stick-slip train that is enough to change the trajectory.  So the
first step is fixed here at :data:`STEP0_FRACTION` of the time span unless ``step0`` is
given.  The progress bar follows the one integration from a watcher thread (IDAS
releases the GIL) instead of restarting IDAS in pieces, so a run on a terminal gives the
same numbers as one in a script.

IDAS integrates the compiled grouped kernels (:mod:`ltdmodel.codegen.library`,
:mod:`ltdmodel.compiler.grouping`) when a C compiler is found, and the flat SX in CasADi's
virtual machine otherwise or with ``LTDMODEL_CODEGEN=0``; :func:`backend` chooses, logs
the choice on the ``ltdmodel`` logger and ``Result.stats`` records it.
"""

import hashlib
import io
import logging
import re
import sys
import threading
import time as _time
import warnings

import casadi as ca
import numpy as np

from ltdmodel.config import SOLVER_DEFAULTS, STEP0_FRACTION, codegen_enabled
from ltdmodel.errors import ModelError, SimulationError
from ltdmodel.solvers.result import Result

log = logging.getLogger("ltdmodel")

#: IDAS options of simulate() unless given (ltdmodel.config)
DEFAULTS = SOLVER_DEFAULTS

_HINTS = {
    "IDA_TOO_MUCH_WORK": "raise max_num_steps, or look for an undamped stiff oscillation "
                         "or a smoothing width so small that the solver crawls",
    "IDA_ERR_FAIL": "loosen reltol/abstol, or widen the smoothing parameters (switching "
                    "velocity, force width) of the component that changes fastest",
    "IDA_CONV_FAIL": "widen the smoothing parameters, check units of stiff parameters, or "
                     "loosen the tolerances",
    "IDA_LSETUP_FAIL": "the Newton matrix is singular: a constraint may be of index 2 or a "
                       "stiffness zero",
    "IDA_LSOLVE_FAIL": "the Newton matrix is singular: a constraint may be of index 2 or a "
                       "stiffness zero",
    "IDA_RES_FAIL": "the model produced NaN or inf: check parameters and the range of tables",
    "IDA_REP_RES_ERR": "the model produced NaN or inf: check parameters and the range of tables",
}


_CASADI = "CasADi - "
_NAN = re.compile(r"(?:NaN|Inf) detected for output (\w+), at \(row (\d+), col (\d+)\)")


class NanWarnings(io.TextIOBase):
    """Stands in for ``sys.stderr`` during a run: CasADi's "NaN detected" warnings (one
    per failed evaluation, tens of thousands when IDAS keeps retrying) are counted and
    the first is kept, for the SimulationError; everything else passes through."""

    def __init__(self, model):
        self.model = model
        self.count = 0
        self.first = None  # (output, row)
        self._buf = ""
        self._target = None

    def __enter__(self):
        self._target, sys.stderr = sys.stderr, self
        return self

    def __exit__(self, *exc):
        sys.stderr = self._target
        if self._buf:
            self._target.write(self._buf)
        self._buf = ""
        return False

    def write(self, text):  # CasADi writes a line in many small pieces
        self._buf += text
        while self._buf:
            if self._buf.startswith(_CASADI):
                nl = self._buf.find("\n")
                if nl < 0:
                    break
                line, self._buf = self._buf[:nl + 1], self._buf[nl + 1:]
                m = _NAN.search(line)
                if m is None:
                    self._target.write(line)
                    continue
                self.count += 1
                if self.first is None:
                    self.first = (m.group(1), int(m.group(2)))
            elif _CASADI.startswith(self._buf):
                break  # perhaps the start of a CasADi line
            else:
                k = self._buf.find(_CASADI[0], 1)
                out, self._buf = ((self._buf, "") if k < 0
                                  else (self._buf[:k], self._buf[k:]))
                self._target.write(out)
        return len(text)

    def flush(self):
        if self._target is not None:
            self._target.flush()

    def summary(self):
        """One sentence for the error message, or ''."""
        if not self.count:
            return ""
        out, row = self.first
        m = self.model
        what = {"ode": lambda i: f"the rate of '{m.state_names[i]}'",
                "alg": lambda i: f"the residual of {m.alg_labels[i]}"}.get(out)
        try:
            first = what(row) if what else f"output '{out}' row {row}"
        except IndexError:
            first = f"output '{out}' row {row}"
        return (f" The model evaluated to NaN or inf {self.count} times (CasADi's warnings not "
                f"printed); first: {first}.")


def _grid_key(t):
    return hashlib.sha1(np.ascontiguousarray(t, dtype=float).tobytes()).hexdigest()


def solver_options(model, options):
    """DEFAULTS updated with the model's own ``solver_defaults`` (its system's, e.g. the
    pneumatic brake's BDF order), then with ``options``; vector options (IDAS's per-state
    ``abstolv``, on the scaled states like ``abstol``) become tuples, so that they can key
    the caches."""
    opts = dict(DEFAULTS)
    opts.update(model.solver_defaults)
    opts.update(options or {})
    for k, v in opts.items():
        if isinstance(v, (list, tuple, np.ndarray)):
            opts[k] = tuple(float(a) for a in np.ravel(v))
    n = model.nx + model.nz
    if "abstolv" in opts and len(opts["abstolv"]) != n:
        raise ModelError(f"simulate(): abstolv needs one tolerance per state and algebraic "
                         f"variable of model '{model.name}' ({n}), got {len(opts['abstolv'])}")
    return opts


def _with_first_step(options, t):
    """``options`` with IDAS's first step ``step0`` set from the time span, if not given."""
    return {"step0": STEP0_FRACTION * float(t[-1] - t[0]), **(options or {})}


def use_codegen(model, codegen):
    """Resolve ``codegen`` to the options of the compiled DAE (a dict, key ``layout``:
    "grouped", the default, or "flat"; the others go to :mod:`ltdmodel.codegen.library`), or to
    ``None`` for the SX virtual machine.

    ``None`` (the default): compiled when a C compiler is found, unless the environment
    variable ``LTDMODEL_CODEGEN`` is "0", which forces the virtual machine.  ``False``:
    the virtual machine; ``True``: compiled (grouped); a dict: compiled with its options."""
    if codegen is None:
        codegen = codegen_enabled()
    if codegen is False:
        return None
    cg = {"layout": "grouped"}
    if codegen is not True:
        cg.update(codegen)
    return {k: tuple(v) if isinstance(v, list) else v for k, v in cg.items()}


def vm_reason(codegen):
    """Why the virtual machine runs when :func:`use_codegen` gives None."""
    return ("codegen=False" if codegen is False
            else "LTDMODEL_CODEGEN=0 forces the virtual machine")


def backend(model, codegen=None):
    """``(dae, info)``: what to pass to ``casadi.integrator`` as the DAE and which path
    it is, ``info = {"backend": "C grouped" | "C flat" | "SX VM", "backend_reason": ...}``.
    The compiled external Function when ``codegen`` asks for it and the compiler works,
    otherwise the SX dict of ``model.dae()``; the choice and its reason are logged (a
    fallback from a requested compilation as a warning).  Cached on the model:
    parameters never trigger a recompile."""
    cg = use_codegen(model, codegen)
    key = ("backend", None if cg is None else tuple(sorted(cg.items())))

    def build():
        if cg is None:
            why = vm_reason(codegen)
            log.info("model '%s': SX virtual machine (%s)", model.name, why)
            return model.dae(), {"backend": "SX VM", "backend_reason": why}
        from ltdmodel.codegen import library as cgmod

        opts = dict(cg)
        layout = opts.pop("layout")
        try:
            if layout == "grouped":
                f, why = cgmod.grouped_dae_function(model, **opts)
            elif layout == "flat":
                f = cgmod.dae_function(model.dae(), **opts)
                why = "compiled (flat layout)" if f is not None else "flat codegen failed"
            else:
                raise ModelError(f"simulate(): codegen layout must be 'grouped' or 'flat', "
                                 f"got {layout!r}")
        except RuntimeError as err:  # CasADi could not build or generate the functions
            f, why = None, f"code generation failed: {str(err).splitlines()[-1][:200]}"
        if f is None:
            log.warning("model '%s': falling back to the SX virtual machine: %s",
                        model.name, why)
            return model.dae(), {"backend": "SX VM", "backend_reason": why}
        log.info("model '%s': compiled C, %s layout (%s)", model.name, layout, why)
        return f, {"backend": f"C {layout}", "backend_reason": why}

    return model.function(key, build)


def dae_for(model, codegen=None):
    """What to pass to ``casadi.integrator`` as the DAE (see :func:`backend`)."""
    return backend(model, codegen)[0]


def integrator(model, t, codegen=None, *, cache=True, **options):
    """The cached CasADi IDAS integrator of ``model`` on the output grid ``t``
    (``codegen``: see :func:`dae_for`; first step: see the module docstring).  With
    ``cache`` False, one built for the caller alone (the cached one if there is one): it
    is freed with the caller's last reference (:func:`simulate`'s ``keep_integrator``)."""
    t = np.asarray(t, dtype=float)
    opts = solver_options(model, _with_first_step(options, t))
    cg = use_codegen(model, codegen)
    key = ("idas", _grid_key(t), tuple(sorted(opts.items())),
           None if cg is None else tuple(sorted(cg.items())))

    def build():
        return ca.integrator(f"{model.name}_idas", "idas", dae_for(model, codegen),
                             float(t[0]), [float(v) for v in t], opts)

    if not cache and key not in model._cache:
        return build()
    return model.function(key, build)


def segment_integrator(model, n, **options):
    """IDAS on a time-scaled copy of the DAE: integrates from ``t_a`` over ``h`` seconds
    with ``n`` equal output intervals; ``t_a`` and ``h`` are extra trailing parameters.
    Used for failure diagnosis without building one integrator per interval."""
    opts = solver_options(model, options)
    key = ("segment", n, tuple(sorted(opts.items())))

    def build():
        dae = model.dae()
        tau = ca.SX.sym("tau")
        ta, h = ca.SX.sym("t_a"), ca.SX.sym("h")
        tt = ta + h * tau
        sc = {
            "x": dae["x"], "z": dae["z"], "p": ca.vertcat(dae["p"], ta, h), "t": tau,
            "ode": h * ca.substitute(dae["ode"], dae["t"], tt),
            "alg": ca.substitute(dae["alg"], dae["t"], tt),
        }
        return ca.integrator(f"{model.name}_segment", "idas", sc, 0.0,
                             list(np.linspace(0.0, 1.0, n + 1)), opts)

    return model.function(key, build)


def check_initial(model, x0, z0, p, t0, initial):
    """Report non-finite residuals and initial values the states contradict."""
    ode, alg = model.start_residual_function()(x0, z0, p, t0)
    ode, alg = np.asarray(ode).ravel(), np.asarray(alg).ravel()
    bad = [model.state_names[i] for i in np.flatnonzero(~np.isfinite(ode))]
    bad += [model.alg_labels[i] for i in np.flatnonzero(~np.isfinite(alg))]
    if bad:
        raise ModelError(
            f"the model is not finite at the initial point (t = {t0:g} s): "
            f"{', '.join(bad[:10])}; check the parameters and initial values"
        )
    given = {n: v for n, v in (initial or {}).items() if n not in model._sindex}
    if not given:
        return
    y = np.asarray(model.observable_function()(x0, z0, p, t0)).ravel()
    for name, value in given.items():
        i = model.observable_index(name)
        expr = model.observables[i]
        if ca.depends_on(expr, model.z) if model.nz else False:
            continue  # determined by IDAS's calc_ic; checked after the first output
        if not np.isclose(y[i], value, rtol=1e-6, atol=1e-9):
            unit = model.info[name].unit if name in model.info else ""
            deps = [s.name() for s in ca.symvar(expr)]
            raise ModelError(
                f"initial value of '{name}' = {value} {unit}"
                f" is inconsistent with the initial states: they give {y[i]:.6g} "
                f"(it is determined by {', '.join(deps) or 'constants'}); set the states instead"
            )


def simulate(model, t, params=None, initial=None, *, progress=None, codegen=None,
             keep_integrator=True, **options):
    """Integrate ``model`` over the output times ``t`` (s, increasing; ``t[0]`` is the
    start).

    ``params``: name -> value (SI) overriding parameter defaults; ``initial``: state
    name -> value (SI) overriding start values.  ``options`` go to IDAS
    (defaults in :data:`DEFAULTS`: reltol 1e-6, abstol 1e-8, csparse, for small models;
    trains: pass ``components.train.spec.TOLERANCES``, reltol 1e-4 / abstol 1e-5, what the
    validated studies use and ``Train.simulate`` applies: several times faster on a train
    (benchmarks/results/bench_own_train.txt), peak forces within 1 kN of 1e-5 / 1e-6
    (docs/validation.md); ``abstolv``, one
    absolute tolerance per state in ``model.state_names`` order, replaces ``abstol``; both
    apply to the states divided by their nominal values).
    ``progress``: show a tqdm bar on stderr (default: only on a terminal, for models
    of more than 50 states).  ``codegen``: integrate compiled C code of the grouped DAE
    and its Jacobian (:mod:`ltdmodel.codegen.library`; None, the default: compiled when a C
    compiler is found unless ``LTDMODEL_CODEGEN=0``; True, False, or a dict of options);
    without a compiler, or if it fails, the SX virtual machine runs, and
    ``Result.stats["backend"]`` / ``["backend_reason"]`` say which path ran and why.
    ``step0``: IDAS's first step (s; default
    ``STEP0_FRACTION`` of the time span, so that the output grid does not change the
    trajectory).
    ``keep_integrator``: keep the integrator in the model's cache for the next run on the
    same grid (the default: a sweep builds it once); False frees it when the run ends,
    before the Result is made: CasADi's integrator over ``n`` output times holds a dense
    output pattern as large as the trajectory (8 bytes per value), which a one-off run
    (``ltd simulate``) would otherwise carry through its outputs, CSV and figures.
    Returns a :class:`~ltdmodel.solvers.result.Result`.
    """
    t = np.asarray(t, dtype=float).ravel()
    if t.size < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise ModelError("simulate(): t must hold at least two finite, increasing times")
    p = model.parameter_vector(params)
    x0 = model.state_vector(initial)
    z0 = model.alg_start.copy()
    check_initial(model, x0, z0, p, float(t[0]), initial)
    nom = model.state_nominal
    xs0 = x0 / nom

    if progress is None:
        progress = sys.stderr.isatty() and model.nx > 50

    options = _with_first_step(options, t)
    tb = _time.perf_counter()
    F = integrator(model, t, codegen=codegen, cache=keep_integrator, **options)
    build_time = _time.perf_counter() - tb

    tw, tc = _time.perf_counter(), _time.process_time()
    args = {"x0": xs0, "z0": z0, "p": p}
    run = _Run(F, args)
    with NanWarnings(model) as nan:
        try:
            _run_watched(run, t, model.name) if progress else run()
        except RuntimeError as err:
            raise diagnose_failure(model, t, xs0, z0, p, options, err, nan) from None
    if nan.count:  # IDAS recovered by smaller steps: say so once
        warnings.warn(f"simulate(): model '{model.name}':{nan.summary()} IDAS recovered by "
                      "reducing its step.", RuntimeWarning, stacklevel=2)
    X, Z = run.out["xf"], run.out["zf"]
    stats = _stats(run.stats(), options.get("record_time", False))
    wall, cpu = _time.perf_counter() - tw, _time.process_time() - tc
    del run, F  # with keep_integrator False, the integrator and its pattern are freed here
    stats.update(backend(model, codegen)[1])
    X *= nom[:, None]  # in place: the run's own buffer, no second copy of the trajectory
    res = Result(model, t, X, Z, p, stats=stats, wall_time=wall, build_time=build_time,
                 options=solver_options(model, options), cpu_time=cpu)
    for name, value in (initial or {}).items():
        if name not in model._sindex and not np.isclose(res[name][0], value, rtol=1e-6,
                                                        atol=1e-9):
            raise ModelError(
                f"initial value of '{name}' = {value} is inconsistent with the initial states: "
                f"the consistent value is {res[name][0]:.6g}; set the states instead"
            )
    return res


class _Run:
    """One call of the integrator ``F`` with ``args``, its outputs ``xf`` and ``zf``
    written straight into numpy arrays (CasADi's FunctionBuffer): converting the returned
    DM of a whole trajectory to numpy costs about 0.1 us per value, a second for the
    212-vehicle brake on a 10 ms grid.  The call releases the GIL (the progress bar reads
    :meth:`stats` meanwhile); on failure it is repeated as a plain call, which raises
    CasADi's error with IDAS's message."""

    def __init__(self, F, args):
        self.F, self.args = F, args
        self.buf, self.ev = F.buffer()
        self._keep = []
        for name, value in args.items():
            a = np.ascontiguousarray(np.asarray(value, dtype=float).ravel(order="F"))
            self._keep.append(a)
            if a.size:
                self.buf.set_arg(F.index_in(name), memoryview(a))
        self.out = {}
        for name in ("xf", "zf"):
            i = F.index_out(name)
            flat = np.zeros(F.nnz_out(i))
            if flat.size:
                self.buf.set_res(i, memoryview(flat))
            self.out[name] = flat.reshape(F.size_out(i), order="F")

    def __call__(self):
        _RUNNING[id(self.F)] = self
        try:
            self.ev()
        finally:
            _RUNNING.pop(id(self.F), None)
        if self.buf.ret() != 0:
            self.F(**self.args)  # raises with the message (and statistics) of the failure
            raise RuntimeError("the integrator failed (no message)")

    def stats(self):
        return self.buf.stats()


#: integrator Function id -> its run in progress (:func:`live_stats`)
_RUNNING = {}


def live_stats(F):
    """IDAS's statistics (``tcur``, ``nsteps``, ...) of the integrator ``F`` while
    :func:`simulate` runs it in another thread (the run evaluates ``F`` through a buffer
    whose statistics are its own), else ``F.stats()`` of its last plain call."""
    run = _RUNNING.get(id(F))
    return run.stats() if run is not None else F.stats()


def _stats(s, timing=False):
    keys = ("nsteps", "netfails", "nncfails", "nfevals", "nlinsetups", "nniters")
    out = {k: int(s[k]) for k in keys if k in s}
    if timing:  # the integrator option record_time: CPU time (s) and calls per function
        out.update({k: float(v) for k, v in s.items()
                    if k.startswith(("t_proc_", "n_call_")) and v})
    return out


def _run_watched(run, t, name):
    """``run()`` in a worker thread while a tqdm bar follows IDAS's current time.

    The integrator's statistics (``tcur``) are updated at every output time and can be
    read while it runs; the run itself is the same single call as without the bar."""
    from tqdm import tqdm

    box = {}

    def work():
        try:
            run()
        except BaseException as err:  # re-raised in the caller's thread
            box["err"] = err

    worker = threading.Thread(target=work, name=f"{name}-idas", daemon=True)
    t0, span = float(t[0]), float(t[-1] - t[0])
    with tqdm(total=round(span, 3), desc=name, file=sys.stderr, leave=False,
              unit="s", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]"
              ) as bar:
        worker.start()
        while worker.is_alive():
            worker.join(0.2)
            try:
                now = float(run.stats().get("tcur", t0)) - t0
            except RuntimeError:
                continue
            bar.n = max(0.0, min(now, span))  # the first poll may see the last run's time
            bar.refresh()
    if "err" in box:
        raise box["err"]


def diagnose_failure(model, t, xs0, z0, p, options, err, nan=None):
    msg = str(err)
    flag = next((f for f in _HINTS if f in msg), None)
    hint = _HINTS.get(flag, "loosen the tolerances or widen the smoothing parameters")
    if nan is None:  # capture the diagnosis run's warnings at least
        with NanWarnings(model) as nan:
            return diagnose_failure(model, t, xs0, z0, p, options, err, nan)
    # find the last output time reached, one interval at a time
    F = segment_integrator(model, 1, **options)
    xs, zs, reached = xs0, z0, float(t[0])
    for a, b in zip(t[:-1], t[1:]):
        try:
            out = F(x0=xs, z0=zs, p=np.concatenate([p, [a, b - a]]))
        except RuntimeError:
            break
        xs, zs = np.asarray(out["xf"])[:, -1], np.asarray(out["zf"])[:, -1]
        reached = float(b)
    last = dict(zip(model.state_names, (xs * model.state_nominal).tolist()))
    return SimulationError(
        f"IDAS failed on model '{model.name}' after t = {reached:g} s (last output time "
        f"reached) of [{t[0]:g}, {t[-1]:g}] s: {flag or msg.splitlines()[-1]}. Try: {hint}."
        + nan.summary(),
        time_reached=reached, last_state=last, solver_message=flag or msg, hint=hint,
        nan_warnings=nan.count)
