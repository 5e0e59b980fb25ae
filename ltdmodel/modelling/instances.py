"""Instances bound to a prototype: a component built once per structure, its copies by data.

A train's couplings are a handful of structures: every unit between two vehicles of the
same gear types is built from the same arguments, and building its declarations in
Python costs about 2.5 ms (each parameter, state, flange, equation, output and
constraint is one to three CasADi calls at 15-30 us, plus the expression templates'
calls).  :func:`instance_of` makes such a unit from a built one, the *prototype*: the
same declarations under another name, on fresh symbols, its expressions (equations,
outputs, constraints and the SX attributes the component keeps) given by one call of
one CasADi Function of the prototype's symbols, built once per prototype.  A call of a
Function on symbols re-creates its operations in its own order with CasADi's
construction-time simplifications, so the instance's graph is the one its constructor
would build, operation for operation (ltdmodel.modelling.templates says the same of the
expression templates; tests/modelling/test_instances.py checks it, and the grouping
pass's pinned digests of whole trains).

What makes this right is the caller's promise: the instance is what the component's
constructor would build from the prototype's arguments with only the name changed (its
parameter values are the prototype's, so its constraints hold as the prototype's did and
are not checked again).  The prototype must have no children and no connections of its
own.  Connection checks of its connectors (``check_connection``) are not copied: they
belong to the caller's wiring and are the caller's to set again.
"""

import copy
import re

import casadi as ca

from ltdmodel.errors import ModelError
from ltdmodel.modelling.component import (
    _PARAMETERS,
    _STATES,
    Component,
    Connector,
    Constraint,
    Equation,
    LazyText,
)

#: what a Component's own tables are (everything else in its __dict__ is the subclass's)
_TABLES = ("name", "parent", "_parameters", "_variables", "_flanges", "_outputs",
           "_children", "_equations", "_constraints", "_connections", "_names")


class _Binding:
    """The prototype's symbols, the free symbols its expressions read from outside (the
    time, shared parameters), and the Function from both to its expressions."""

    def __init__(self, proto):
        own = []
        for p in proto._parameters.values():
            own.append(p.symbol)
        for v in proto._variables.values():
            own.append(v.symbol)
            if v.derivative is not None:
                own.append(v.derivative)
        self.own = own
        self.index = {s.element_hash(): i for i, s in enumerate(own)}
        exprs = []  # in the order bind() reads them back
        for e in proto._equations:
            exprs.append(e.residual)
            if isinstance(e.label, LazyText) and e.label.exprs is not None:
                exprs.extend(e.label.exprs)
        exprs += [expr for expr, _, _ in proto._outputs.values()]
        for c in proto._constraints:
            exprs += [c.lhs, c.rhs]
        attributes = []
        _collect(proto.__dict__, attributes)
        exprs += attributes
        own_set = set(self.index)
        free = [s for s in ca.symvar(ca.veccat(*exprs)) if s.element_hash() not in own_set]
        self.free = free
        # on placeholders: a call re-creates an operation only where an input differs
        # from the function's own symbol, so a function of the prototype's symbols would
        # hand every instance the prototype's nodes of what reads only free symbols
        # (``gap / 2`` of a shared gap), a graph its constructor would not build
        inputs = [ca.SX.sym(f"in{i}") for i in range(len(own) + len(free))]
        on_own = ca.Function("prototype", own + free, exprs)
        self.function = ca.Function("instance", inputs, on_own.call(inputs))
        self.prefix = re.compile(r"(?<![\w.])" + re.escape(proto.name) + r"\.")
        self.shape = _shape(proto)


def _shape(proto):
    """What a binding was built from (a prototype changed since gets a new one)."""
    return (len(proto._parameters), len(proto._variables), len(proto._equations),
            len(proto._outputs), len(proto._constraints),
            tuple(k for k in proto.__dict__ if k not in _TABLES and k != "_binding"))


def _collect(d, out):
    """The SX values among the subclass's attributes (in tuples, lists and dicts too)."""
    for key, value in d.items():
        if key in _TABLES:
            continue
        _collect_value(value, out)


def _collect_value(value, out):
    if isinstance(value, ca.SX):
        out.append(value)
    elif isinstance(value, (tuple, list)):
        for v in value:
            _collect_value(v, out)
    elif isinstance(value, dict):
        for v in value.values():
            _collect_value(v, out)


def _renamed(symbol, pattern, name):
    """A fresh symbol named as ``symbol`` with the prototype's name replaced."""
    new, n = pattern.subn(name + ".", symbol.name(), count=1)
    if n != 1:
        raise ModelError(f"instance_of: symbol '{symbol.name()}' does not carry its "
                         "component's name")
    return ca.SX.sym(new)


def instance_of(proto, name):
    """A component of ``proto``'s class named ``name``, with ``proto``'s declarations
    bound to fresh symbols (module docstring); not yet added to a parent."""
    if proto._children or proto._connections:
        raise ModelError(f"instance_of: {proto._where()} has children or connections of "
                         "its own; only a leaf component can be a prototype")
    Component.__init__(object.__new__(type(proto)), name)  # the name's check
    b = proto.__dict__.get("_binding")
    if b is None or b.shape != _shape(proto):
        b = proto.__dict__["_binding"] = _Binding(proto)
    new = object.__new__(type(proto))
    new.__dict__.update(name=name, parent=None, _children={}, _connections=[],
                        _names=set(proto._names))
    fresh = [_renamed(s, b.prefix, name) for s in b.own]
    values = iter(b.function.call(fresh + b.free))
    k = iter(fresh)
    new._parameters = {}
    for pname, p in proto._parameters.items():
        q = copy.copy(p)
        q.symbol, q.owner = next(k), new
        new._parameters[pname] = q
        _PARAMETERS[q.symbol.element_hash()] = q
    new._variables = {}
    for vname, v in proto._variables.items():
        w = copy.copy(v)
        w.symbol, w.owner = next(k), new
        if v.derivative is not None:
            w.derivative = next(k)
            _STATES[w.symbol.element_hash()] = w
        new._variables[vname] = w
    new._equations = []
    for e in proto._equations:
        residual = next(values)
        label = e.label
        if isinstance(label, LazyText):
            if label.exprs is not None:
                shown = tuple(next(values) for _ in label.exprs)
                label = label.like(shown)
            else:
                label = LazyText(lambda t=label: b.prefix.sub(name + ".", str(t)))
        new._equations.append(Equation(residual, label, new))
    new._outputs = {oname: (next(values), unit, description)
                    for oname, (_, unit, description) in proto._outputs.items()}
    new._constraints = [Constraint(next(values), next(values), c.strict, c.text, c.reason,
                                   new) for c in proto._constraints]
    mapped = {}  # id(prototype's connector) -> the instance's
    new._flanges = {}
    for fname, fl in proto._flanges.items():
        g = copy.copy(fl)
        g.owner = new
        g.__dict__.pop("check_connection", None)
        for attr, value in vars(fl).items():
            if isinstance(value, ca.SX):
                setattr(g, attr, _symbol_of(value, b, fresh))
        new._flanges[fname] = g
        mapped[id(fl)] = g
    for key, value in proto.__dict__.items():
        if key not in _TABLES and key != "_binding":
            new.__dict__[key] = _rebound(value, values, mapped)
    return new


def _symbol_of(symbol, b, fresh):
    """The instance's symbol of one of the prototype's own symbols."""
    i = b.index.get(symbol.element_hash()) if symbol.is_symbolic() else None
    if i is None:
        raise ModelError("instance_of: a connector variable is not its owner's symbol")
    return fresh[i]


def _rebound(value, values, mapped):
    """An attribute of the instance: SX values from the Function's outputs (in
    :func:`_collect`'s order), the prototype's connectors by the instance's, containers
    rebuilt, anything else (numbers, arrays, functions, data) shared."""
    if isinstance(value, ca.SX):
        return next(values)
    if isinstance(value, Connector):
        return mapped.get(id(value), value)
    if isinstance(value, (tuple, list)):
        return type(value)(_rebound(v, values, mapped) for v in value)
    if isinstance(value, dict):
        return {k: _rebound(v, values, mapped) for k, v in value.items()}
    return value
