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

A prototype may be a composite (a pneumatic wagon brake: its distributor valve,
reservoirs and cylinder): its descendants are copied with it, under their own names (a
child's symbols carry only its own name), their connections among themselves and the
attributes that name them mapped to the instance's, all its expressions from the one
Function call.  An instance is a copy of the prototype as it was when bound
(:func:`bind_now`): :class:`Prototypes` binds a key's first component as its constructor
left it, before the caller wires it (a brake-pipe segment's joint replaces two of its
equations in place: each instance's joint does the same to its own).

What makes this right is the caller's promise: the instance is what the component's
constructor would build from the prototype's arguments with only the name changed (its
parameter values are the prototype's, so its constraints hold as the prototype's did and
are not checked again).  Connection checks of its connectors (``check_connection``) are
not copied: they belong to the caller's wiring and are the caller's to set again.
"""

import re

import casadi as ca

from ltdmodel.errors import ModelError
from ltdmodel.modelling.component import (
    Component,
    Connector,
    Constraint,
    Equation,
    LazyText,
    check_name,
    register,
)
from ltdmodel.modelling.templates import building_directly

#: what a Component's own tables are (everything else in its __dict__ is the subclass's)
_TABLES = ("name", "parent", "_parameters", "_variables", "_flanges", "_outputs",
           "_children", "_equations", "_constraints", "_connections", "_names")


#: this module's own attributes of a prototype
_OWN = ("_binding", "_placeholders")


class _SXSlot:
    """Where an SX value was among a node's attributes (its value is the Function's)."""


_SX = _SXSlot()


class _Node:
    """One component of a prototype as it was when bound: its declarations' Python
    objects and labels, its connectors (with the index of each of their symbols), its
    children and connections, its attributes with their SX values left as slots."""

    def __init__(self, node, index):
        self.node, self.cls, self.name = node, type(node), node.name
        self.parameters = list(node._parameters.items())
        self.variables = list(node._variables.items())
        self.labels = [e.label for e in node._equations]
        self.outputs = [(oname, unit, desc) for oname, (_, unit, desc) in node._outputs.items()]
        self.constraints = [(c.strict, c.text, c.reason) for c in node._constraints]
        self.names = set(node._names)
        self.flanges = [(fname, fl, dict(fl.__dict__),
                         [(attr, index[v.element_hash()]) for attr, v in vars(fl).items()
                          if isinstance(v, ca.SX)]) for fname, fl in node._flanges.items()]
        self.children = list(node._children.items())
        self.connections = list(node._connections)
        self.attributes = [(key, _skeleton(value)) for key, value in node.__dict__.items()
                           if key not in _TABLES and key not in _OWN]


class _Binding:
    """The prototype's symbols (its own and its descendants', depth first), the free
    symbols its expressions read from outside (the time, shared parameters), the
    Function from both to its expressions, and what it was made of (:class:`_Node`)."""

    def __init__(self, proto, arguments=()):
        nodes = list(proto.walk())  # the prototype and its descendants
        own, names = [], []
        self.prefix = re.compile(r"(?<![\w.])" + re.escape(proto.name) + r"\.")
        for node in nodes:
            mine = []
            for p in node._parameters.values():
                mine.append(p.symbol)
            for v in node._variables.values():
                mine.append(v.symbol)
                if v.derivative is not None:
                    mine.append(v.derivative)
            own += mine
            # a descendant's symbols carry its own name, which an instance keeps
            names += ([_split_name(s, self.prefix) for s in mine] if node is proto
                      else [s.name() for s in mine])
        self.names = names
        index = {s.element_hash(): i for i, s in enumerate(own)}
        exprs = []  # in the order instance_of() reads them back: node by node, then
        for node in nodes:  # every node's attributes
            for e in node._equations:
                exprs.append(e.residual)
                if isinstance(e.label, LazyText) and e.label.exprs is not None:
                    exprs.extend(e.label.exprs)
            exprs += [expr for expr, _, _ in node._outputs.values()]
            for c in node._constraints:
                exprs += [c.lhs, c.rhs]
        for node in nodes:
            _collect(node.__dict__, exprs)
        own_set = set(index) | {a.element_hash() for a in arguments}
        free = [s for s in ca.symvar(ca.veccat(*exprs)) if s.element_hash() not in own_set]
        self.free = free
        self.n_arguments = len(arguments)
        # on placeholders: a call re-creates an operation only where an input differs
        # from the function's own symbol, so a function of the prototype's symbols would
        # hand every instance the prototype's nodes of what reads only free symbols
        # (``gap / 2`` of a shared gap), a graph its constructor would not build
        inputs = [ca.SX.sym(f"in{i}") for i in range(len(own) + len(arguments) + len(free))]
        on_own = ca.Function("prototype", own + list(arguments) + free, exprs)
        self.function = ca.Function("instance", inputs, on_own.call(inputs))
        self.nodes = [_Node(node, index) for node in nodes]


def _collect(d, out):
    """The SX values among the subclass's attributes (in tuples, lists and dicts too)."""
    for key, value in d.items():
        if key in _TABLES or key in _OWN:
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


def _skeleton(value):
    """An attribute with its SX values (in :func:`_collect`'s order) as slots, its
    containers copied (a later change of the prototype's is not the instances')."""
    if isinstance(value, ca.SX):
        return _SX
    if isinstance(value, (tuple, list)):
        return type(value)(_skeleton(v) for v in value)
    if isinstance(value, dict):
        return {k: _skeleton(v) for k, v in value.items()}
    return value


def _split_name(symbol, pattern):
    """``(head, tail)`` of a symbol's name around its component's name (``der(`` and
    ``F)`` of ``der(cpl1.F)``)."""
    m = pattern.search(symbol.name())
    if m is None:
        raise ModelError(f"instance_of: symbol '{symbol.name()}' does not carry its "
                         "component's name")
    return symbol.name()[:m.start()], symbol.name()[m.end():]


def _copied(obj, **changes):
    """A shallow copy of a declaration (Parameter, Variable) with ``changes``."""
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    return new


def bind_now(proto, arguments=()):
    """Bind ``proto`` as it is now (``arguments``: its placeholder symbols): its
    instances are copies of it as it was here, whatever the caller changes in it later
    (:class:`Prototypes` binds a key's first component as its constructor left it,
    before the caller wires it: a pipe segment's joint replaces equations in place)."""
    proto.__dict__["_binding"] = _Binding(proto, arguments)


def instance_of(proto, name, arguments=()):
    """A component of ``proto``'s class named ``name``: ``proto``'s declarations (and
    its descendants', their connections among themselves) bound to fresh symbols, as
    ``proto`` was when bound (:func:`bind_now`; here, if it was not yet); not yet added
    to a parent.  ``arguments``: for a prototype built on placeholder symbols of its
    constructor's SX arguments (:meth:`Prototypes.build`), the instance's own
    (scalars)."""
    check_name(name, type(proto).__name__)
    if "_binding" not in proto.__dict__:
        bind_now(proto)
    b = proto.__dict__["_binding"]
    if len(arguments) != b.n_arguments:
        raise ModelError(f"instance_of: {proto._where()} takes {b.n_arguments} arguments, "
                         f"got {len(arguments)}")
    dot = name + "."
    fresh = [ca.SX.sym(n if isinstance(n, str) else n[0] + dot + n[1]) for n in b.names]
    values = iter(b.function.call(fresh + list(arguments) + b.free))
    symbols = iter(fresh)
    mapped = {}  # id(the prototype's node or connector) -> the instance's
    root = b.nodes[0]
    copies = [_node_copy(n, name if n is root else n.name, symbols, values, fresh, mapped,
                         b.prefix if n is root else None) for n in b.nodes]
    for n, new in zip(b.nodes, copies):
        new._children = {cname: mapped[id(c)] for cname, c in n.children}
        for child in new._children.values():
            child.parent = new
        new._connections = [tuple(mapped[id(fl)] for fl in group) for group in n.connections]
    for n, new in zip(b.nodes, copies):
        for key, value in n.attributes:
            new.__dict__[key] = _rebound(value, values, mapped)
    return copies[0]


def _node_copy(n, name, symbols, values, fresh, mapped, prefix):
    """One component of an instance: the declarations of ``n`` (a :class:`_Node`) on
    the next ``symbols`` (of the instance's ``fresh`` ones), its expressions the next
    ``values``; ``prefix``: the root's name pattern (its labels printed under the new
    name), None for a descendant (its name is kept)."""
    new = object.__new__(n.cls)
    new.__dict__.update(name=name, parent=None, _children={}, _connections=[],
                        _names=set(n.names))
    mapped[id(n.node)] = new
    new._parameters = parameters = {}
    for pname, p in n.parameters:
        q = parameters[pname] = _copied(p, symbol=next(symbols), owner=new)
        register(q)
    new._variables = variables = {}
    for vname, v in n.variables:
        if v.derivative is None:
            variables[vname] = _copied(v, symbol=next(symbols), owner=new)
        else:
            w = variables[vname] = _copied(v, symbol=next(symbols), owner=new,
                                           derivative=next(symbols))
            register(w)
    new._equations = equations = []
    for label in n.labels:
        residual = next(values)
        if isinstance(label, LazyText):
            if label.exprs is not None:
                label = label.like(tuple(next(values) for _ in label.exprs))
            elif prefix is not None:
                label = LazyText(lambda t=label, dot=name + ".": prefix.sub(dot, str(t)))
        equations.append(Equation(residual, label, new))
    new._outputs = {oname: (next(values), unit, description)
                    for oname, unit, description in n.outputs}
    new._constraints = [Constraint(next(values), next(values), strict, text, reason, new)
                        for strict, text, reason in n.constraints]
    new._flanges = {}
    for fname, fl, attributes, indices in n.flanges:
        g = object.__new__(type(fl))
        g.__dict__.update(attributes)
        g.owner = new
        g.__dict__.pop("check_connection", None)
        for attr, i in indices:
            g.__dict__[attr] = fresh[i]
        new._flanges[fname] = g
        mapped[id(fl)] = g
    return new


class Prototypes:
    """The components of one build bound to prototypes: :meth:`build` builds the first
    component of a key and binds the others to it (the caller's key says "built from the
    same arguments"; None: always built)."""

    def __init__(self):
        self._first = {}

    def build(self, key, name, make, bind=instance_of, arguments=()):
        """``make()`` for the first ``key`` (or a None key, or inside
        ``direct_building()``), else ``bind(prototype, name)``.

        With ``arguments`` (SX scalars that differ between the instances, such as each
        brake's local pipe reduction: the key holds the rest), ``make`` takes them as
        positional arguments; the prototype is then built once on placeholder symbols,
        kept out of the model, and every component of the key is bound to it with its
        own ``arguments``."""
        if key is None or building_directly() or not all(
                isinstance(a, ca.SX) and a.is_scalar() and not a.is_constant()
                for a in arguments):  # a constant argument is built as its constructor would
            return make(*arguments)
        proto = self._first.get(key)
        if not arguments:
            if proto is None:
                proto = self._first[key] = make()
                bind_now(proto)  # as its constructor left it
                return proto
            return bind(proto, name)
        if proto is None:
            placeholders = [ca.SX.sym(f"argument{i}") for i in range(len(arguments))]
            proto = self._first[key] = make(*placeholders)
            bind_now(proto, placeholders)
            proto.__dict__["_placeholders"] = placeholders  # alive as long as it is
        return instance_of(proto, name, arguments)


def _rebound(value, values, mapped):
    """An attribute of the instance from its skeleton (:func:`_skeleton`): SX values
    from the Function's outputs (in :func:`_collect`'s order), the prototype's
    components and connectors by the instance's, containers rebuilt, anything else
    (numbers, arrays, functions, data) shared."""
    if value is _SX:
        return next(values)
    if isinstance(value, (Connector, Component)):  # the instance's own, if it has it
        return mapped.get(id(value), value)
    if isinstance(value, (tuple, list)):
        return type(value)(_rebound(v, values, mapped) for v in value)
    if isinstance(value, dict):
        return {k: _rebound(v, values, mapped) for k, v in value.items()}
    return value
