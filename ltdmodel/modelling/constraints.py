"""Run-time checks of the components' parameter constraints, and the bounds they imply.

A component declares its relations once (:meth:`ltdmodel.modelling.component.Component.constraint`:
``h1 + h2 < tan(theta)``, ``k > 0``, ...); compile() collects them into the Model.  The
constructor checked them with the declared values; here they are checked again for the
values that enter at run time (``simulate(params=...)``, ``sensitivities(values=...)``,
fits, sweeps), before IDAS starts, and turned into a box of parameter values that
satisfies all of them jointly, for fitting and optimisation (an optimiser confined to
it can never step into a self-locking gear).
"""

import itertools

import casadi as ca
import numpy as np

from ltdmodel.errors import ConstraintError, ModelError
from ltdmodel.modelling.component import Constraint

#: bisection steps of the boundary of a constraint along one parameter (relative
#: resolution 2**-60 of the bracket)
_BISECT = 60


class _Compiled:
    """All constraints of a model as one CasADi function p -> (lhs, rhs)."""

    def __init__(self, model):
        cons = model.constraints
        index = {q.symbol.element_hash(): i for i, q in enumerate(model.parameters)}
        self.constraints = cons
        self.uses = []  # per constraint: indices of the parameters it involves
        for c in cons:
            used = []
            for s in ca.symvar(ca.vertcat(c.lhs, c.rhs)):
                i = index.get(s.element_hash())
                if i is None:
                    raise ModelError(
                        f"model '{model.name}': the constraint {c.text} of "
                        f"{c.owner._where()} uses '{s.name()}', which is not a parameter of "
                        "the model (its owner was not added?)")
                used.append(i)
            self.uses.append(used)
        lhs = ca.vertcat(*[c.lhs for c in cons]) if cons else ca.SX(0, 1)
        rhs = ca.vertcat(*[c.rhs for c in cons]) if cons else ca.SX(0, 1)
        self.f = ca.Function("constraints", [model.p], [lhs, rhs])
        self.strict = np.array([c.strict for c in cons], dtype=bool)

    def sides(self, p):
        lhs, rhs = self.f(p)
        return np.asarray(lhs, dtype=float).ravel(), np.asarray(rhs, dtype=float).ravel()

    def ok(self, p):
        """Per constraint: does it hold at p (NaN: no)."""
        lhs, rhs = self.sides(p)
        with np.errstate(invalid="ignore"):
            return np.where(self.strict, lhs < rhs, lhs <= rhs)


def compiled(model):
    c = model.__dict__.get("_constraints_compiled")
    if c is None:
        c = model._constraints_compiled = _Compiled(model)
    return c


class _Owner:
    """Where a restored constraint was declared (the text of its owner's ``_where()``)."""

    def __init__(self, where):
        self.where = where

    def _where(self):
        return self.where


def saved(model):
    """The model's constraints as plain data (ltdmodel.codegen.model_cache): the
    serialised function p -> (lhs, rhs), each constraint's parameters, and per constraint
    (text, reason, strict, where declared)."""
    cc = compiled(model)
    rows = [(c.text, c.reason, c.strict, c.owner._where()) for c in cc.constraints]
    return {"function": cc.f.serialize(), "uses": cc.uses, "rows": rows}


def restore(model, data):
    """Attach :func:`saved`'s ``data`` to a model restored without its symbols: its
    checks, bounds and messages are those of the model it was saved from."""
    cc = _Compiled.__new__(_Compiled)
    cc.constraints = [Constraint(None, None, strict, text, reason, _Owner(where))
                      for text, reason, strict, where in data["rows"]]
    cc.uses = data["uses"]
    cc.f = ca.Function.deserialize(data["function"])
    cc.strict = np.array([c.strict for c in cc.constraints], dtype=bool)
    model.constraints = cc.constraints
    model._constraints_compiled = cc


def check(model, p):
    """Raise :class:`~ltdmodel.errors.ConstraintError` naming the first constraint that
    the parameter vector ``p`` violates: its component, the relation, the model's names
    and values of the parameters it involves, and why it must hold."""
    if not model.constraints:
        return
    cc = compiled(model)
    ok = cc.ok(p)
    if ok.all():
        return
    bad = np.flatnonzero(~ok)
    k = int(bad[0])
    c = cc.constraints[k]
    lhs, rhs = cc.sides(p)
    given = [(model.parameter_names[i], float(p[i]), model.parameters[i].unit)
             for i in cc.uses[k]]
    same = sum(1 for j in bad[1:] if cc.constraints[j].text == c.text)
    more = (f" (the same constraint fails in {same} other component"
            f"{'s' if same > 1 else ''})" if same else "")
    raise ConstraintError(f"model '{model.name}': "
                          + c.message(float(lhs[k]), float(rhs[k]), given) + more,
                          constraint=c, parameters=[g[0] for g in given])


def bounds(model, names, values=None, within=None):
    """A box ``(lower, upper)`` of the parameters ``names`` around their current values
    (defaults with ``values`` applied) inside which every declared bound and constraint
    holds, the other parameters held at their current values.

    Each parameter's interval is first found alone (the declared bounds, ``within`` if
    given, then each constraint's boundary along it, by bisection); then, while a corner
    of the box violates a constraint, the box is shrunk towards the current point.  The
    corners are the worst points if each constraint is monotone in each parameter over
    the box (as ``h1 + h2 < tan(theta)``, ``k > 0``, a range of theta are)."""
    p0 = model.parameter_vector(values)
    idx = [model.parameter_index(n) for n in names]
    x0 = p0[idx]
    lo, hi = _declared_box(model, names, idx, p0, within)
    if not model.constraints:
        return lo, hi
    cc = compiled(model)
    involved = [k for k, u in enumerate(cc.uses) if set(u) & set(idx)]
    if not involved:
        return lo, hi

    def feasible(x):
        p = p0.copy()
        p[idx] = x
        return bool(cc.ok(p)[involved].all())

    def violation(x):
        p = p0.copy()
        p[idx] = x
        lhs, rhs = cc.sides(p)
        lhs, rhs = lhs[involved], rhs[involved]
        with np.errstate(invalid="ignore"):
            bad = ~np.where(cc.strict[involved], lhs < rhs, lhs <= rhs)
        gap = (lhs - rhs) / np.maximum(np.abs(lhs) + np.abs(rhs), 1e-300)
        return float(np.sum(np.where(bad, np.nan_to_num(gap, nan=1.0) + 1.0, 0.0)))

    for j in range(len(idx)):
        for side in (-1, 1):
            end = _end_alone(feasible, x0, j, side, lo[j] if side < 0 else hi[j])
            if side < 0:
                lo[j] = end
            else:
                hi[j] = end
    box = _shrunk_jointly(violation, x0, lo, hi)
    if box is None:
        raise ModelError(f"model '{model.name}': no box around the current values of "
                         f"{', '.join(names)} satisfies the constraints jointly")
    return box


def _declared_box(model, names, idx, p0, within):
    """The box of the declared bounds of the parameters at ``idx`` (intersected with
    ``within``); a ModelError naming a parameter whose current value lies outside it."""
    n = len(idx)
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    for j, i in enumerate(idx):
        q = model.parameters[i]
        if q.lower is not None:
            # an open bound (positive=True): the nearest end a bisection towards it finds
            lo[j] = q.lower + (abs(p0[i] - q.lower) * 2.0**-_BISECT if q.lower_open else 0.0)
        if q.upper is not None:
            hi[j] = q.upper
    if within is not None:
        w_lo, w_hi = (np.broadcast_to(np.asarray(b, dtype=float), (n,)) for b in within)
        lo, hi = np.maximum(lo, w_lo), np.minimum(hi, w_hi)
    x0 = p0[idx]
    if np.any(x0 < lo) or np.any(x0 > hi):
        j = int(np.flatnonzero((x0 < lo) | (x0 > hi))[0])
        raise ModelError(f"model '{model.name}': parameter '{names[j]}' = {x0[j]:.6g} lies "
                         f"outside the box [{lo[j]:.6g}, {hi[j]:.6g}] it is to be bounded in")
    return lo, hi


def _end_alone(feasible, x0, j, side, end):
    """The end of parameter ``j``'s interval on ``side`` (-1 lower, +1 upper), the others
    at ``x0``: ``end`` if it is feasible, else the constraint's boundary by bisection
    (towards an infinite ``end``: expanding until it fails, or ``end`` if it never does)."""
    x = x0.copy()
    if np.isfinite(end):
        x[j] = end
        if feasible(x):
            return end
        good, bad = x0[j], end
    else:
        step = max(abs(x0[j]), 1.0)
        good, bad = x0[j], None
        for _ in range(60):
            x[j] = x0[j] + side * step
            if not feasible(x):
                bad = x[j]
                break
            good = x[j]
            step *= 2.0
        if bad is None:
            return end
    for _ in range(_BISECT):
        x[j] = 0.5 * (good + bad)
        if feasible(x):
            good = x[j]
        else:
            bad = x[j]
    return good


def _shrunk_jointly(violation, x0, lo, hi):
    """The box ``(lo, hi)`` shrunk towards ``x0`` until no corner violates a constraint:
    while a corner fails, the ends of that corner whose retreat (alone) reduces the
    violation move 10 % towards ``x0`` (all ends if none helps); None after 200 rounds."""
    n = len(x0)

    def corners(a, b):
        for sides in itertools.islice(itertools.product((0, 1), repeat=n), 4096):
            yield sides, np.where(np.array(sides) == 1, b, a)

    for _ in range(200):
        a, b = np.where(np.isfinite(lo), lo, x0), np.where(np.isfinite(hi), hi, x0)
        shrink = np.zeros((n, 2), dtype=bool)
        for sides, c in corners(a, b):
            v = violation(c)
            if v == 0.0:
                continue
            for j in range(n):
                back = c.copy()
                back[j] = x0[j]
                if violation(back) < v:
                    shrink[j, sides[j]] = True
        if not shrink.any():
            if all(violation(c) == 0.0 for _, c in corners(a, b)):
                return lo, hi
            shrink[:] = True  # no single end helps: shrink them all
        lo = np.where(shrink[:, 0] & np.isfinite(lo), x0 + 0.9 * (lo - x0), lo)
        hi = np.where(shrink[:, 1] & np.isfinite(hi), x0 + 0.9 * (hi - x0), hi)
    return None
