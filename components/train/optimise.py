"""Optimisation of a train's own outputs over its symbolic parameters (``ltd optimise``).

:func:`optimise` takes a Train, decision variables with bounds (``{"slave_lag": (0, 10)}``,
names and patterns as ``ltd sensitivity`` reads them: components.train.sensitivity), an
output to minimise and constraints on outputs (``"distance<=1.05x"``: relative to the
starting point's value; ``"final_speed<=0.1"``: absolute, SI), and returns the optimum
verified by a plain re-simulation.

The steps (docs/optimisation.md, "ltd optimise"):

1. a plain run at the train's own values (the *starting point*: ``objective_start`` and
   the reference of the relative constraints);
2. a coarse grid of ``grid`` points per variable over the box, or its half fraction
   (``design="half"``; plain runs, the true values): IPOPT starts from its best feasible
   point (or the starting point when that is inside the box and better), since peak
   forces have several local minima;
3. IPOPT (casadi.nlpsol, limited-memory Hessian, bounds honoured exactly) on values and
   exact gradients from IDAS forward sensitivities (ltdmodel.solvers.sensitivity): the
   max_* outputs as smooth maxima whose sharpness, scale and reference are fixed at the
   IPOPT start, so the problem keeps one definition through the iterations; optionally
   stopped once an iteration improves the objective by less than ``min_improvement``;
4. a plain re-simulation of IPOPT's end point; the optimum is the better of it and the
   best feasible grid point (the best point a plain run verified): ``verified`` when
   IPOPT did not fail (:data:`IPOPT_ENDED`), the optimum meets every constraint (true
   values, to :data:`CONSTRAINT_TOL`, IPOPT's own tolerance) and no feasible grid point
   is better than it by more than :data:`VERIFY_FRACTION` of its objective.

``evaluations`` counts plain-run equivalents: each plain run is one, each run with
sensitivities its process CPU time over the mean CPU time of the plain runs (the C
compilers that build a library run in other processes and are not counted; the one-off
construction of the sensitivity function in this process is; a run that fails counts
too); ``evaluation_counts`` gives IDAS's mean steps of both kinds beside, a count that
the machine's load does not move.
"""

import itertools
import re
import time

import casadi as ca
import numpy as np
from ltdmodel.components.train.sensitivity import (
    SHARPNESS,
    TOLERANCES,
    output_specs,
    select_parameters,
)

import ltdmodel as ltd
from ltdmodel.errors import ModelError
from ltdmodel.solvers.sensitivity import SmoothMax, sensitivities

#: points per decision variable of the globalising grid (grid ** k plain runs)
GRID = 3
#: the grid may hold at most this many points (a larger one: fewer points per variable)
MAX_GRID_POINTS = 256
#: IPOPT's iteration limit
MAX_ITER = 12
#: the optimum is verified when no feasible grid point is better by more than this
#: fraction of its objective (brake-timing's check: docs/optimisation.md)
VERIFY_FRACTION = 0.01
#: IPOPT's constraint tolerance (its constr_viol_tol, absolute in the constraint's SI
#: unit) and the verification's: a plain run meets ``OUTPUT<=LIMIT`` when its value is
#: at most LIMIT + CONSTRAINT_TOL * max(1, |LIMIT|) (docs/optimisation.md)
CONSTRAINT_TOL = 1e-4
#: IPOPT options: limited-memory Hessian (no second derivatives), bounds kept exactly
IPOPT_OPTIONS = {"ipopt.hessian_approximation": "limited-memory", "ipopt.print_level": 0,
                 "print_time": False, "ipopt.tol": 1e-5, "ipopt.acceptable_tol": 1e-4,
                 "ipopt.constr_viol_tol": CONSTRAINT_TOL,
                 "ipopt.sb": "yes", "ipopt.bound_relax_factor": 0.0}
#: IPOPT's statuses of a run that ended at a point it stands by (an iteration or time
#: limit included); any other status is a failure: the optimum is then not verified
IPOPT_ENDED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "Maximum_Iterations_Exceeded",
               "Search_Direction_Becomes_Too_Small", "Feasible_Point_Found",
               "Maximum_CpuTime_Exceeded", "Maximum_WallTime_Exceeded")
#: the absolute tolerance of the one direction of a value run (:class:`Problem`): so large
#: that IDAS's error and Newton tests see only the DAE's states
UNCHECKED_ABSTOL = 1e20
#: the globalisation's designs (:func:`candidate_points`)
DESIGNS = ("full", "half")

_CONSTRAINT = re.compile(r"^\s*(\S.*?)\s*(<=|>=)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
                         r"\s*(x?)\s*$")


class Constraint:
    """``NAME<=VALUE``, ``NAME>=VALUE`` or with ``x`` after the value: relative to the
    starting point's value of NAME (``distance<=1.05x``)."""

    def __init__(self, text):
        m = _CONSTRAINT.match(str(text))
        if not m:
            raise ModelError(f"constraint '{text}' cannot be read: write OUTPUT<=VALUE, "
                             "OUTPUT>=VALUE or OUTPUT<=FACTORx (relative to the starting "
                             "point), e.g. distance<=1.05x")
        self.text = str(text).strip()
        self.output, self.op, self.relative = m.group(1), m.group(2), m.group(4) == "x"
        self.value = float(m.group(3))

    def limit(self, start_value):
        """The limit in SI: the value, or the factor times the starting point's value."""
        return self.value * start_value if self.relative else self.value

    def met(self, value, limit, slack=CONSTRAINT_TOL):
        """Whether ``value`` meets the limit up to ``slack`` * max(1, |limit|) (by
        default IPOPT's constraint tolerance; 0: exactly)."""
        tol = slack * max(1.0, abs(limit))
        return value <= limit + tol if self.op == "<=" else value >= limit - tol


def decision_variables(train, model, vary):
    """[(parameter name, low, high)] of ``vary`` ({pattern: (low, high)}; a pattern that
    matches several parameters makes each a variable with those bounds)."""
    if not vary:
        raise ModelError("give at least one decision variable (--vary P=LOW:HIGH)")
    out = []
    for pattern, bounds in dict(vary).items():
        try:
            lo, hi = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise ModelError(f"decision variable '{pattern}': bounds must be two numbers "
                             f"(LOW, HIGH), got {bounds!r}") from None
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ModelError(f"decision variable '{pattern}': bounds must be finite, got "
                             f"{lo:g}:{hi:g}")
        if not lo < hi:
            raise ModelError(f"decision variable '{pattern}': LOW must be below HIGH, got "
                             f"{lo:g}:{hi:g}")
        for name in select_parameters(train, model, [pattern]):
            if any(name == n for n, _, _ in out):
                raise ModelError(f"decision variable '{name}' is given twice (by "
                                 f"'{pattern}' and an earlier --vary)")
            out.append((name, lo, hi))
    return out


class Problem(ca.Callback):
    """x -> (first output, the other outputs) for IPOPT, ``outputs`` the
    sensitivity outputs (Final, SmoothMax, ...) over the times ``t`` (start, end) and x the
    parameters ``names``, clipped to ``box`` (lower, upper); ``start``: the initial states
    (or a callable of the parameter values), ``opts``: IDAS options.  Values and exact
    Jacobian come from one IDAS forward-sensitivity run, cached per point because IPOPT
    asks for the value and the Jacobian at the same x; ``account`` (a list) receives the
    process CPU time of each run (a failed one too), ``steps`` IDAS's steps.  With
    ``cheap_trials`` a point where IPOPT asks only for values (a line search's trial
    point) gets a *value run* instead: the same integrator and outputs with one direction
    kept out of IDAS's error test (``fsens_abstol`` :data:`UNCHECKED_ABSTOL`;
    sensitivities() needs a parameter), so the steps of a plain run at these
    tolerances; its CPU times go to ``value_account``."""

    def __init__(self, model, t, outputs, names, box, start=None, opts=None, account=None,
                 cheap_trials=False, value_account=None):
        ca.Callback.__init__(self)
        self.model, self.t, self.outputs, self.names = model, np.asarray(t), outputs, names
        self.lo, self.hi = (np.asarray(b, dtype=float) for b in box)
        self.start, self.opts = start, dict(opts or {})
        self.account = [] if account is None else account
        self.cheap_trials = cheap_trials
        self.value_account = [] if value_account is None else value_account
        self.ng = len(outputs) - 1
        self.cache, self.value_cache = {}, {}
        self.calls = 0
        self.steps = []
        self.trace = []  # (kind of run, point, objective) in IPOPT's order
        self.value_asked = False
        self.construct("objective", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 2 if self.ng else 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(len(self.names), 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1 if i == 0 else self.ng, 1)

    def _key(self, x):
        # IPOPT may step outside the bounds by rounding (~1e-9)
        x = np.clip(np.asarray(x, dtype=float).ravel(), self.lo, self.hi)
        return tuple(np.round(x, 12))

    def values(self, x):
        """The outputs at x: the gradient run's if there is one, else a value run (with
        ``cheap_trials``) or a gradient run."""
        key = self._key(x)
        if key in self.cache or not self.cheap_trials or not self.value_asked:
            self.value_asked = True  # IPOPT's start: its gradient is always asked for
            return self.point(x)[0]
        if key not in self.value_cache:
            c0 = time.process_time()
            try:
                s = sensitivities(self.model, self.t, self.outputs, self.names[:1],
                                  values=dict(zip(self.names, key)), initial=self.start,
                                  method="forward",
                                  **{**self.opts, "fsens_abstol": UNCHECKED_ABSTOL})
            finally:
                self.value_account.append(time.process_time() - c0)
            self.value_cache = {key: s.values}
            self.trace.append(("value", key, float(s.values[0])))
        return self.value_cache[key]

    def point(self, x):
        key = self._key(x)
        if key not in self.cache:
            self.calls += 1
            c0 = time.process_time()
            try:
                s = sensitivities(self.model, self.t, self.outputs, self.names,
                                  values=dict(zip(self.names, key)), initial=self.start,
                                  method="forward", **self.opts)
            finally:  # a failed run cost what it cost
                self.account.append(time.process_time() - c0)
            self.steps.append(int(s.stats.get("nsteps", 0)))
            self.trace.append(("gradient", key, float(s.values[0])))
            self.cache = {key: (s.values, s.jacobian)}
        return self.cache[key]

    def eval(self, args):
        y = self.values(args[0])
        return [ca.DM(y[0])] + ([ca.DM(y[1:])] if self.ng else [])

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        outer = self
        n, ng = len(self.names), self.ng

        class Jac(ca.Callback):
            def __init__(self):
                ca.Callback.__init__(self)
                self.construct(name, opts)

            def get_n_in(self):
                return 1 + outer.get_n_out()  # x, then the nominal outputs

            def get_n_out(self):
                return outer.get_n_out()

            def get_sparsity_in(self, i):
                return (ca.Sparsity.dense(n, 1) if i == 0
                        else ca.Sparsity.dense(1 if i == 1 else ng, 1))

            def get_sparsity_out(self, i):
                return ca.Sparsity.dense(1 if i == 0 else ng, n)

            def eval(self, args):
                _, J = outer.point(args[0])
                return [ca.DM(J[0:1, :])] + ([ca.DM(J[1:, :])] if ng else [])

        self._jac = Jac()
        return self._jac


def gradient_spec(item, run, sharpness):
    """The output of the gradient runs: a max_force over every coupling as the cosh form
    of SmoothMax (|f| aggregated as +f and -f, as brake-timing has always used it), any
    other output as ``ltd sensitivity`` defines it."""
    if getattr(item, "sign", None) == 0 and item.window is None:
        top = item.true_value(run)
        scale = top if top > 0 else 1.0
        return SmoothMax(item.forces, sharpness, scale=scale, reference=scale,
                         absolute=True, label=item.name)
    return item.spec(run, sharpness)


def candidate_points(lo, hi, grid, design="full"):
    """The globalisation's points: the full grid of ``grid`` points per variable, or with
    ``design="half"`` and ``grid`` 2 the half fraction of the two-level grid (the last
    variable's level the product of the others' levels, +-1): 2^(k-1) corners that still
    hold all four combinations of any two variables' bounds (resolution III), for k >= 3;
    for fewer variables the full grid."""
    if design not in DESIGNS:
        raise ModelError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")
    k = len(lo)
    if design == "half" and grid != 2:
        raise ModelError(f"design 'half' is a two-level design: give grid=2, got {grid}")
    if design == "full" or k < 3:
        return [np.array(x) for x in itertools.product(*(np.linspace(a, b, grid)
                                                         for a, b in zip(lo, hi)))]
    out = []
    for signs in itertools.product((-1, 1), repeat=k - 1):
        levels = (*signs, int(np.prod(signs)))
        out.append(np.array([a if s < 0 else b for s, a, b in zip(levels, lo, hi)]))
    return out


class PlainRuns:
    """Plain runs of ``model`` on the grid ``t`` (IDAS ``tolerances``; ``start`` the
    equilibrium start callable or None) with the true values of the outputs ``items``;
    keeps the process CPU time and IDAS's step count of each run."""

    def __init__(self, model, t, start, tolerances, items):
        self.model, self.t, self.start = model, t, start
        self.tolerances, self.items = tolerances, items
        self.cpu, self.steps = [], []

    def __call__(self, values):
        initial = self.start(values) if self.start is not None and values else None
        c0 = time.process_time()
        try:
            res = ltd.simulate(self.model, self.t, params=values, initial=initial,
                               progress=False, **self.tolerances)
        finally:  # a failed run cost what it cost
            self.cpu.append(time.process_time() - c0)
        self.steps.append(int(res.stats.get("nsteps", 0)))
        return res, {k: o.true_value(res) for k, o in self.items.items()}


def _output_items(train, model, minimise, constraints, outputs, t_end):
    """(output names, {name: output object}): the objective first, then each constrained
    output once; ``outputs`` {name: object} take the place of built-in ones."""
    extra = dict(outputs or {})
    names = list(dict.fromkeys([minimise] + [c.output for c in constraints]))
    known = [o for o in names if o not in extra]
    specs = output_specs(train, model, known, t_end) if known else []
    return names, {**dict(zip(known, specs)), **extra}


def _constraint_bounds(outputs, constraints, limits):
    """lbg, ubg of IPOPT's g: one row per constrained output (``outputs[1:]``), its
    constraints intersected."""
    g_lo, g_hi = [], []
    for o in outputs[1:]:
        a, b = -np.inf, np.inf
        for c in constraints:
            if c.output == o:
                if c.op == "<=":
                    b = min(b, limits[c.text])
                else:
                    a = max(a, limits[c.text])
        g_lo.append(a)
        g_hi.append(b)
    return g_lo, g_hi


class StopWhenFlat(ca.Callback):
    """IPOPT's iteration callback: stop (status User_Requested_Stop) after an iteration
    that lowered the objective by less than ``fraction`` of its value, at a point whose
    constraints hold to IPOPT's :data:`CONSTRAINT_TOL`."""

    def __init__(self, nx, ng, lbg, ubg, fraction):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.fraction = nx, ng, fraction
        self.lbg, self.ubg = np.asarray(lbg, dtype=float), np.asarray(ubg, dtype=float)
        self.history, self.stopped = [], False
        self.construct("stop_when_flat", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        size = {"x": self.nx, "f": 1, "g": self.ng, "lam_x": self.nx, "lam_g": self.ng,
                "lam_p": 0}[n]
        return ca.Sparsity.dense(size, 1)

    def eval(self, args):
        f = float(args[1])
        g = np.asarray(args[2], dtype=float).ravel()
        violation = float(np.max(np.concatenate([[0.0], g - self.ubg, self.lbg - g])))
        flat = (len(self.history) > 0 and self.history[-1] - f < self.fraction * abs(f)
                and violation <= CONSTRAINT_TOL)
        self.history.append(f)
        self.stopped = self.stopped or flat
        return [ca.DM(1.0 if flat else 0.0)]


def _ipopt(model, t, specs, names, box, start, gradient_tolerances, x_start, scale,
           constraints, outputs, limits, max_iter, min_improvement, cheap_trials,
           ipopt_options):
    """IPOPT from ``x_start`` on the gradient runs: (end point, solver stats, the
    :class:`Problem` with the CPU times and IDAS steps of its runs, whether
    :class:`StopWhenFlat` stopped it)."""
    f = Problem(model, t[[0, -1]], specs, names, box, start,
                {**TOLERANCES, **(gradient_tolerances or {})}, cheap_trials=cheap_trials)
    x = ca.MX.sym("x", len(names))
    out = f(x)
    # the objective scaled in the expression, as brake-timing's verified run had it (the
    # gradient runs at loose tolerances amplify a round-off difference of IPOPT's steps)
    nlp = {"x": x, "f": (out[0] if constraints else out) / scale}
    bounds = {}
    if constraints:
        nlp["g"] = out[1]
        g_lo, g_hi = _constraint_bounds(outputs, constraints, limits)
        bounds = {"lbg": g_lo, "ubg": g_hi}
    options = {**IPOPT_OPTIONS, **(ipopt_options or {}), "ipopt.max_iter": int(max_iter)}
    stop = None
    if min_improvement is not None:
        stop = StopWhenFlat(len(names), len(outputs) - 1, bounds.get("lbg", []),
                            bounds.get("ubg", []), float(min_improvement))
        options["iteration_callback"] = stop
    solver = ca.nlpsol("ipopt", "ipopt", nlp, options)
    sol = solver(x0=list(x_start), lbx=box[0], ubx=box[1], **bounds)
    x_end = np.clip(np.asarray(sol["x"], dtype=float).ravel(), box[0], box[1])
    return x_end, solver.stats(), f, bool(stop is not None and stop.stopped)


def _counts(plain, problem):
    """``evaluations`` (plain-run equivalents) and ``evaluation_counts``: each plain run
    one, each gradient run and value run its process CPU time over the plain runs' mean;
    IDAS's steps beside, a count that the machine's load does not move."""
    mean_plain = float(np.mean(plain.cpu))
    cpu_grad, cpu_value = problem.account, problem.value_account
    counts = {
        "plain_runs": len(plain.cpu), "gradient_runs": len(cpu_grad),
        "gradient_run_cost": (float(np.mean(cpu_grad)) / mean_plain if cpu_grad else 0.0),
        "plain_run_cpu_s": mean_plain,
        "plain_run_steps": float(np.mean(plain.steps)) if plain.steps else 0.0,
        "gradient_run_steps": float(np.mean(problem.steps)) if problem.steps else 0.0}
    if problem.cheap_trials:
        counts["value_runs"] = len(cpu_value)
        counts["value_run_cost"] = (float(np.mean(cpu_value)) / mean_plain if cpu_value
                                    else 0.0)
    return float(len(plain.cpu) + (sum(cpu_grad) + sum(cpu_value)) / mean_plain), counts


def _check_options(t_end, grid, min_improvement):
    """The checks of optimise()'s numbers; the grid as an int."""
    if not t_end > 0:
        raise ModelError(f"t_end must be positive, got {t_end}")
    grid = int(grid)
    if grid < 2:
        raise ModelError(f"grid must be at least 2 points per variable, got {grid}")
    if min_improvement is not None and not min_improvement > 0:
        raise ModelError(f"min_improvement must be positive, got {min_improvement}")
    return grid


def _candidates(lo, hi, grid, design, points):
    """The globalisation's points: ``points`` clipped to the box, or the grid's."""
    if points is not None:
        return [np.clip(np.asarray(x, dtype=float), lo, hi) for x in points]
    out = candidate_points(lo, hi, grid, design)
    if len(out) > MAX_GRID_POINTS:
        raise ModelError(f"a grid of {grid} points for each of {len(lo)} variables is "
                         f"{len(out)} runs, more than {MAX_GRID_POINTS}: give fewer points "
                         "(--grid) or fewer variables")
    return out


def _best_feasible(runs, minimise, feasible, constraints, where):
    """(objective, index) of the best run [(x, (result, outputs))] that meets the
    constraints exactly; an error naming ``where`` when none does."""
    ok = [(y[minimise], i) for i, (_, (_, y)) in enumerate(runs) if feasible(y)]
    if not ok:
        raise ModelError(f"no point of {where} meets the constraints "
                         f"{', '.join(c.text for c in constraints)}: relax them or "
                         "widen the bounds")
    return min(ok)


def ipopt_failed(status, stopped_flat):
    """Whether IPOPT's return ``status`` is a failure: not one of :data:`IPOPT_ENDED`
    nor the stop of :class:`StopWhenFlat`."""
    return status not in IPOPT_ENDED and not (stopped_flat
                                              and status == "User_Requested_Stop")


def optimise(train, vary, minimise, subject_to=(), *, t_end, dt=0.01, grid=GRID,
             max_iter=MAX_ITER, sharpness=SHARPNESS, tolerances=None,
             gradient_tolerances=None, model=None, keep_results=False, points=None,
             outputs=None, design="full", min_improvement=None, cheap_trials=False,
             ipopt_options=None):
    """Minimise the output ``minimise`` of ``train``'s run over ``t_end`` s by the
    parameters of ``vary`` ({name or pattern: (low, high)}, SI) subject to ``subject_to``
    (strings, see :class:`Constraint`), as a JSON-able dict: ``optimum`` {parameter:
    value}, ``objective_start`` (the starting point's true value), ``objective`` (the
    optimum's, plain re-simulation), ``constraints`` {constraint: the optimum's value},
    ``limits`` {constraint: limit in SI}, ``verified`` and ``verification``,
    ``evaluations`` (plain-run equivalents) and ``evaluation_counts``, ``start``
    {parameter: IPOPT's start}, ``ipopt`` (iterations, status), ``grid`` (its points'
    values), ``warnings``.  The optimum is the best point that a plain run verified:
    IPOPT's end point, or the best feasible grid point when that is better (a warning
    says so).  ``tolerances``: the plain runs' IDAS options; ``gradient_tolerances``: the
    sensitivity runs' (each on top of components.train.sensitivity.TOLERANCES);
    ``dt``: output interval of the plain runs (s), on which true maxima are read;
    ``model``: the train's compiled model, if at hand; ``keep_results``: add ``results``
    {"baseline", "optimum"}: the Results of those plain runs (not JSON); ``points``: the
    candidate starts [[value per variable], ...] instead of the grid (many variables:
    components.train.handling); ``outputs``: {name: output object} of outputs that
    ``ltd sensitivity`` does not define (``true_value(res)``, ``spec(res, sharpness)``);
    ``design``: "full" grid or its "half" fraction (:func:`candidate_points`);
    ``min_improvement``: stop IPOPT after an iteration that improves the objective by
    less than this fraction (:class:`StopWhenFlat`; None: IPOPT's own criteria);
    ``cheap_trials``: IPOPT's trial points by value runs, gradient runs only where it
    asks for a gradient (:class:`Problem`); ``ipopt_options``: over
    :data:`IPOPT_OPTIONS` (``{"ipopt.nlp_scaling_method": "none"}`` saves the gradient
    run of IPOPT's scaling at its start before it pushes that off the bounds)."""
    grid = _check_options(t_end, grid, min_improvement)
    model = model or ltd.compile(train)
    constraints = [c if isinstance(c, Constraint) else Constraint(c) for c in subject_to]
    vars_ = decision_variables(train, model, vary)
    names = [n for n, _, _ in vars_]
    lo = np.array([v[1] for v in vars_])
    hi = np.array([v[2] for v in vars_])
    explicit = points
    points = _candidates(lo, hi, grid, design, points)
    if minimise in [c.output for c in constraints]:
        raise ModelError(f"output '{minimise}' is both the objective and constrained: "
                         "constrain another output")
    outputs, items = _output_items(train, model, minimise, constraints, outputs, t_end)
    t = np.linspace(0.0, t_end, max(int(round(t_end / dt)), 1) + 1)
    start = train.equilibrium_start if train.equilibrium is not None else None
    plain = PlainRuns(model, t, start, {**TOLERANCES, **(tolerances or {})}, items)

    def feasible(y, slack=0.0):
        return all(c.met(y[c.output], limits[c.text], slack) for c in constraints)

    # 1. the starting point: objective_start and the reference of relative constraints
    p0 = model.parameter_vector()
    x_base = np.array([float(p0[model.parameter_index(n)]) for n in names])
    res_base, y_base = plain({})
    limits = {c.text: c.limit(y_base[c.output]) for c in constraints}
    # 2. the globalisation: IPOPT starts from the best feasible candidate
    runs = [(x, plain(dict(zip(names, x)))) for x in points]
    if np.all((x_base >= lo) & (x_base <= hi)):
        runs.append((x_base, (res_base, y_base)))
    where = (f"the {grid}-point grid" if explicit is None
             else f"the {len(points)} starting candidates")
    best, i_best = _best_feasible(runs, minimise, feasible, constraints, where)
    x_start, (res_start, y_start) = runs[i_best]
    # 3. IPOPT on the smooth outputs, their definition fixed at its start
    specs = [gradient_spec(items[o], res_start, sharpness) for o in outputs]
    box = model.parameter_bounds(names, dict(zip(names, x_start)), within=(lo, hi))
    x_end, stats, problem, flat = _ipopt(
        model, t, specs, names, box, start, gradient_tolerances, x_start,
        abs(best) if best else 1.0, constraints, outputs, limits, max_iter,
        min_improvement, cheap_trials, ipopt_options)
    # 4. verification by a plain run, and the best verified point returned
    if np.array_equal(x_end, x_start):  # IPOPT did not move: its start's run is the check
        res_end, y_end = res_start, y_start
    else:
        res_end, y_end = plain(dict(zip(names, x_end)))
    end_met = feasible(y_end, CONSTRAINT_TOL)
    status = stats["return_status"]
    failed = ipopt_failed(status, flat)
    warnings = []
    if failed:
        warnings.append(f"IPOPT failed ({status}): the optimum is not verified; the best "
                        "point that a plain run verified is reported")
    use_end = end_met and y_end[minimise] <= best
    x_opt, res_opt, y_opt = ((x_end, res_end, y_end) if use_end
                             else (x_start, res_start, y_start))
    if not use_end:
        why = ("does not meet the constraints" if not end_met
               else f"is worse ({y_end[minimise]:.6g} against {best:.6g})")
        warnings.append(f"IPOPT's end point {why}: the best feasible starting candidate, "
                        "IPOPT's start, is reported")
    met = feasible(y_opt, CONSTRAINT_TOL)
    not_worse = best >= y_opt[minimise] - VERIFY_FRACTION * abs(y_opt[minimise])
    evaluations, counts = _counts(plain, problem)
    out = {
        "optimum": {n: float(v) for n, v in zip(names, x_opt)},
        "objective_start": float(y_base[minimise]),
        "objective": float(y_opt[minimise]),
        "constraints": {c.text: float(y_opt[c.output]) for c in constraints},
        "limits": {c.text: float(limits[c.text]) for c in constraints},
        "verified": bool(met and not_worse and not failed),
        "verification": {"constraints_met": bool(met), "best_feasible_grid": float(best),
                         "not_worse_than_grid": bool(not_worse),
                         "fraction": VERIFY_FRACTION, "constraint_tolerance": CONSTRAINT_TOL,
                         "ipopt_end": {"point": {n: float(v) for n, v in zip(names, x_end)},
                                       "objective": float(y_end[minimise]),
                                       "constraints_met": bool(end_met)},
                         "optimum_is": "ipopt_end" if use_end else "grid"},
        "evaluations": evaluations, "evaluation_counts": counts,
        "minimise": minimise, "start": {n: float(v) for n, v in zip(names, x_start)},
        "baseline": {n: float(v) for n, v in zip(names, x_base)},
        "bounds": {n: [float(a), float(b)] for n, a, b in vars_},
        "ipopt": {"iterations": int(stats["iter_count"]), "status": status,
                  "failed": bool(failed), "stopped_flat": flat,
                  "runs": [{"kind": kind, "point": dict(zip(names, map(float, key))),
                            "objective_smooth": value}
                           for kind, key, value in problem.trace]},
        "grid": [{"point": {n: float(v) for n, v in zip(names, x)},
                  "outputs": {k: float(v) for k, v in y.items()}}
                 for x, (_, y) in runs[:len(points)]],
        "design": design if explicit is None else "points",
        "t_end_s": float(t_end), "sharpness": float(sharpness), "warnings": warnings,
    }
    if keep_results:
        out["results"] = {"baseline": res_base, "optimum": res_opt}
    return out
