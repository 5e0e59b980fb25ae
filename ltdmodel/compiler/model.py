"""Model: the compiled DAE, with symbolic parameters, and everything derived from it.

The DAE is semi-explicit, ``x' = ode(x, z, p, t)``, ``0 = alg(x, z, p, t)``, with the
states scaled by their nominal magnitudes (``x = nominal * xs``) before it reaches
IDAS.  Integrators built from it are cached by their options, so changing a
parameter value never rebuilds anything.
"""

import difflib
from collections import OrderedDict

import casadi as ca
import numpy as np

from ltdmodel.config import OUTPUT_FUNCTIONS
from ltdmodel.errors import ModelError
from ltdmodel.modelling import constraints
from ltdmodel.modelling.collection import collection_paused


def _suggest(name, candidates):
    close = difflib.get_close_matches(name, list(dict.fromkeys(candidates)), n=3)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


class Model:
    """A compiled model.  Build with :func:`ltdmodel.compiler`."""

    def __init__(self, *, name, x, z, p, t, ode, alg, state_names, state_start, state_nominal,
                 alg_names, alg_start, alg_labels, parameters, parameter_names,
                 observable_names, observables, info, n_equations_flat, constraints=(),
                 solver_defaults=None, grouped=None, symbolic=None):
        self.name = name
        # the SX of the DAE; ``symbolic``: instead, a function that returns them on first
        # use (a model restored from the model cache, ltdmodel.codegen.model_cache: its
        # run needs only the compiled library, its outputs the observables)
        self._sx = None if symbolic else {"x": x, "z": z, "p": p, "t": t, "ode": ode,
                                          "alg": alg, "observables": observables}
        self._load_symbolic = symbolic
        self._sizes = ((len(state_names), len(alg_names), len(parameter_names)) if symbolic
                       else (x.numel(), z.numel(), p.numel()))
        self.state_names = state_names
        self.state_start = state_start
        self.state_nominal = state_nominal
        self.alg_names = alg_names
        self.alg_start = alg_start
        self.alg_labels = alg_labels
        self.parameters = parameters
        self.parameter_names = parameter_names
        self.observable_names = observable_names
        self.info = info
        self.n_equations_flat = n_equations_flat
        #: the components' relations among parameters (ltdmodel.modelling.constraints)
        self.constraints = list(constraints)
        #: IDAS options this model integrates with unless a caller gives its own (from the
        #: system's ``solver_defaults``; ltdmodel.solvers.simulate.solver_options)
        self.solver_defaults = dict(solver_defaults or {})
        self._pindex = {n: i for i, n in enumerate(parameter_names)}
        self._sindex = {n: i for i, n in enumerate(state_names)}
        self._oindex = {n: i for i, n in enumerate(observable_names)}
        self._grouped_builder = grouped
        self._cache = {}
        self._selections = OrderedDict()  # names -> selection Function, most recent last
        self.builds = 0  # how many integrators / functions were built (for tests)

    # -- the symbolic DAE ---------------------------------------------------------------
    def _symbolic(self, name):
        if self._sx is None:
            self._sx = self._load_symbolic()
        return self._sx[name]

    @property
    def x(self):
        """The states (SX column)."""
        return self._symbolic("x")

    @property
    def z(self):
        """The algebraic unknowns (SX column)."""
        return self._symbolic("z")

    @property
    def p(self):
        """Every parameter's symbol (SX column)."""
        return self._symbolic("p")

    @property
    def t(self):
        """The time symbol."""
        return self._symbolic("t")

    @property
    def ode(self):
        """x' as an expression of x, z, p, t."""
        return self._symbolic("ode")

    @property
    def alg(self):
        """The algebraic residuals, 0 = alg(x, z, p, t)."""
        return self._symbolic("alg")

    @property
    def observables(self):
        """Every named quantity (observable_names order) in x, z, p, t."""
        return self._symbolic("observables")

    # -- sizes and description ----------------------------------------------------------
    @property
    def nx(self):
        return self._sizes[0]

    @property
    def nz(self):
        return self._sizes[1]

    @property
    def np(self):
        return self._sizes[2]

    def __repr__(self):
        return (f"Model({self.name!r}: {self.nx} states, {self.nz} algebraic, "
                f"{self.np} parameters, {self.n_equations_flat} equations before elimination)")

    def parameter_table(self):
        """Rows (name, value, unit, description) of every parameter."""
        return [(n, p.value, p.unit, p.description)
                for n, p in zip(self.parameter_names, self.parameters)]

    # -- parameter and initial vectors --------------------------------------------------
    def parameter_index(self, name):
        try:
            return self._pindex[name]
        except KeyError:
            raise ModelError(f"model '{self.name}' has no parameter '{name}'"
                             + _suggest(name, self.parameter_names)) from None

    def parameter_vector(self, params=None):
        """Default values with ``params`` (name -> value, SI) applied and bound-checked."""
        p = np.array([q.value for q in self.parameters], dtype=float)
        for name, value in (params or {}).items():
            i = self.parameter_index(name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ModelError(f"parameter '{name}' must be a number, got {value!r}") from None
            if not np.isfinite(value):
                raise ModelError(f"parameter '{name}' must be finite, got {value}")
            self.parameters[i].check(value, f"model '{self.name}'")
            p[i] = value
        constraints.check(self, p)
        return p

    def parameter_bounds(self, names, values=None, within=None):
        """``(lower, upper)`` arrays for the parameters ``names``: a box around their
        current values (defaults with ``values`` applied; inside ``within``, a
        ``(lower, upper)`` pair, if given) where every declared bound and constraint
        holds, for fitting and optimisation (:func:`ltdmodel.modelling.constraints.bounds`)."""
        return constraints.bounds(self, names, values, within)

    def state_vector(self, initial=None):
        """Start values with ``initial`` (state name -> value, SI) applied."""
        x0 = self.state_start.copy()
        for name, value in (initial or {}).items():
            if name in self._sindex:
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    raise ModelError(f"initial value of '{name}' must be a number, got "
                                     f"{value!r}") from None
                if not np.isfinite(value):
                    raise ModelError(f"initial value of '{name}' must be finite, got {value}")
                x0[self._sindex[name]] = value
            elif name not in self._oindex:
                raise ModelError(f"model '{self.name}' has no variable '{name}'"
                                 + _suggest(name, self.state_names + self.observable_names))
        return x0

    @property
    def grouped(self):
        """The same DAE as one template per component structure mapped over its instances
        (:class:`ltdmodel.compiler.grouping.GroupedDAE`), built on first use; None for a model
        built without compile()."""
        if "grouped" not in self._cache:
            b = self._grouped_builder
            with collection_paused():  # the pass frees almost nothing (modelling.collection)
                self._cache["grouped"] = b() if b is not None else None
        return self._cache["grouped"]

    def grouped_dae(self):
        """The scaled grouped DAE as an MX Function with the integrator's oracle signature
        (inputs t, x, z, p, u; outputs ode, alg, quad, zero), as :meth:`dae`."""
        if "grouped_dae" not in self._cache:
            g = self.grouped
            t, xs = ca.MX.sym("t"), ca.MX.sym("x", self.nx)
            z, p, u = ca.MX.sym("z", self.nz), ca.MX.sym("p", self.np), ca.MX.sym("u", 0)
            nom = ca.DM(self.state_nominal)
            ode, alg = g.expressions(xs * nom, z, p, t)
            self._cache["grouped_dae"] = ca.Function(
                "dae", [t, xs, z, p, u], [ode / nom, alg, ca.MX(0, 1), ca.MX(0, 1)],
                ca.dyn_in(), ca.dyn_out())
        return self._cache["grouped_dae"]

    # -- CasADi functions (built once, cached) -------------------------------------------
    def _scaled(self):
        if "scaled" not in self._cache:
            xs = ca.SX.sym("xs", self.nx)
            nom = ca.DM(self.state_nominal)
            x_of_xs = xs * nom
            ode = ca.substitute(self.ode, self.x, x_of_xs) / nom
            alg = ca.substitute(self.alg, self.x, x_of_xs)
            self._cache["scaled"] = (xs, ode, alg)
        return self._cache["scaled"]

    def dae(self):
        """The scaled DAE as the dict CasADi's ``integrator`` takes."""
        xs, ode, alg = self._scaled()
        return {"x": xs, "z": self.z, "p": self.p, "t": self.t, "ode": ode, "alg": alg}

    def function(self, key, builder):
        """Cache a derived CasADi object under ``key``; ``builder()`` makes it once."""
        if key not in self._cache:
            self._cache[key] = builder()
            self.builds += 1
        return self._cache[key]

    def residual_function(self):
        """``F(x, z, p, t) -> (ode, alg)`` in unscaled states, for checks."""
        return self.function("residual", lambda: ca.Function(
            "residual", [self.x, self.z, self.p, self.t], [self.ode, self.alg],
            ["x", "z", "p", "t"], ["ode", "alg"]))

    def start_residual_function(self):
        """``F(x, z, p, t) -> (ode, alg)`` for the check of a start (finite residuals):
        :meth:`residual_function`, or the compiled library's for a model restored from the
        model cache (the same residual; its SX is not rebuilt for the check)."""
        return self._cache.get("start-residual") or self.residual_function()

    def observable_function(self):
        """``F(x, z, p, t) -> every named quantity`` in unscaled states."""
        return self.function("observables", lambda: ca.Function(
            "observables", [self.x, self.z, self.p, self.t], [self.observables],
            ["x", "z", "p", "t"], ["y"]))

    def selection_function(self, names):
        """``F(x, z, p, t) -> the named quantities`` (one row per name of ``names``, any
        observables), an SX Function of only their expressions: evaluating it costs what
        those names need, not the whole model.  The last OUTPUT_FUNCTIONS (ltdmodel.config)
        are kept, so a sweep's repeated summaries build each once."""
        key = tuple(names)
        f = self._selections.get(key)
        if f is None:
            rows = [self.observable_index(n) for n in key]
            y = self.observables[rows] if rows else ca.SX(0, 1)
            f = ca.Function("selection", [self.x, self.z, self.p, self.t], [y],
                            ["x", "z", "p", "t"], ["y"])
            self._selections[key] = f
            while len(self._selections) > OUTPUT_FUNCTIONS:
                self._selections.popitem(last=False)
        else:
            self._selections.move_to_end(key)
        return f

    def observable_index(self, name):
        try:
            return self._oindex[name]
        except KeyError:
            raise ModelError(f"model '{self.name}' has no variable or output '{name}'"
                             + _suggest(name, self.observable_names)) from None

    def expression(self, name):
        """The symbolic expression (in x, z, p, t) of any named quantity."""
        return self.observables[self.observable_index(name)]
