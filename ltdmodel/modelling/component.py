"""Components, flanges and equations: the symbolic, acausal building blocks.

A component declares parameters, states, algebraic variables, flanges, equations
(``lhs == rhs``, no causality) and outputs.  Components nest: a composite adds
children and connects their flanges.  Nothing here knows about solvers; compile()
turns the tree into one DAE.

Sign convention (as the Modelica Translational library): positions and velocities
are positive in the direction of travel; ``flange.f`` is the force acting *on the
component* through that flange, positive in the direction of travel.  A connection
makes velocities equal and forces sum to zero (Newton's third law).
"""

import keyword
import re
import types
import weakref
from dataclasses import dataclass, field

import casadi as ca

from ltdmodel.errors import ConstraintError, ModelError

#: The model time (s), shared by every component.
time = ca.SX.sym("t")

# Symbol -> declaration, for der() and for parameters shared by symbol.  Weak: an entry
# lives exactly as long as its declaration (and so its component), so the index never
# grows with the models built and discarded, and a node address can only be reused
# after its entry is gone.  compile() never reads it: it asks the components.
_STATES = weakref.WeakValueDictionary()  # element_hash of a state symbol -> Variable
_PARAMETERS = weakref.WeakValueDictionary()  # element_hash of a parameter symbol -> Parameter
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def shared_parameter(value):
    """The Parameter whose symbol ``value`` is, or None."""
    if isinstance(value, ca.SX) and value.is_scalar() and value.is_symbolic():
        p = _PARAMETERS.get(value.element_hash())
        if p is None:
            raise ModelError(f"{value} is a symbol but not a declared parameter")
        return p
    return None


def declared_parameter(symbol):
    """The Parameter declared with ``symbol``, or None for any other symbol or expression
    (the public way to ask what a symbol is: the index itself is this module's)."""
    if isinstance(symbol, ca.SX) and symbol.is_scalar() and symbol.is_symbolic():
        return _PARAMETERS.get(symbol.element_hash())
    return None


def value_of(x):
    """The numeric value of a number or of a parameter symbol (for construction-time
    checks of components that share parameters)."""
    p = shared_parameter(x)
    return p.value if p is not None else float(x)


def check_name(name, kind):
    """Raise the ModelError of a component named ``name`` of class name ``kind`` unless
    ``name`` is a Python identifier (what :class:`Component` requires)."""
    if not isinstance(name, str) or not _NAME.match(name) or keyword.iskeyword(name):
        raise ModelError(
            f"{kind}: name {name!r} is not a valid identifier "
            "(letters, digits and '_', not starting with a digit)"
        )


def register(declaration):
    """Index a Parameter or a state's Variable by its symbol (for der() and shared
    parameters): by the declarations here and by ltdmodel.modelling.instances's copies."""
    table = _PARAMETERS if isinstance(declaration, Parameter) else _STATES
    table[declaration.symbol.element_hash()] = declaration


def der(x):
    """The time derivative of a state declared with :meth:`Component.state`."""
    if isinstance(x, ca.SX) and x.is_scalar() and x.is_symbolic():
        v = _STATES.get(x.element_hash())
        if v is not None:
            return v.derivative
    raise ModelError(f"der() applies to a state declared with Component.state(), not to {x}")


@dataclass
class Parameter:
    """A named symbolic constant; its value can change without rebuilding the model."""

    name: str
    symbol: ca.SX
    value: float
    unit: str
    description: str
    lower: float | None = None
    upper: float | None = None
    owner: "Component" = field(default=None, repr=False)
    #: the lower bound is open: the value must lie above it (``positive=True``: above 0)
    lower_open: bool = False

    def check(self, value, where):
        """Raise a ModelError naming ``where`` and this parameter unless ``value`` lies
        within its bounds (NaN never lies above an open bound); checked at declaration
        and wherever values enter a compiled model."""
        if self.lower_open and not value > self.lower:
            what = "must be positive" if self.lower == 0 else (
                f"must lie above its lower bound {self.lower} {self.unit}")
            raise ModelError(f"{where}: parameter '{self.name}' = {value} {self.unit} {what} "
                             f"({self.description})")
        if self.lower is not None and value < self.lower:
            raise ModelError(
                f"{where}: parameter '{self.name}' = {value} {self.unit} is below its lower "
                f"bound {self.lower} {self.unit} ({self.description})"
            )
        if self.upper is not None and value > self.upper:
            raise ModelError(
                f"{where}: parameter '{self.name}' = {value} {self.unit} is above its upper "
                f"bound {self.upper} {self.unit} ({self.description})"
            )


@dataclass
class Variable:
    """A state (``kind='state'``) or an algebraic variable (``kind='algebraic'``).

    ``nominal`` is the typical magnitude; compile() scales states by it so that the
    solver's absolute tolerance means the same for a stroke in metres and a force
    in newtons.
    """

    name: str
    symbol: ca.SX
    kind: str
    start: float
    unit: str
    description: str
    nominal: float = 1.0
    owner: "Component" = field(default=None, repr=False)
    derivative: ca.SX = field(default=None, repr=False)  # der(symbol), states only


def _fmt(value, unit=""):
    """A value for an error message: 6 significant digits and its unit (none for '-')."""
    u = f" {unit}" if unit and unit != "-" else ""
    return f"{value:.6g}{u}"


@dataclass
class Constraint:
    """A relation among parameters that must hold for the model to be physical:
    ``lhs < rhs`` (``strict``) or ``lhs <= rhs``.  ``text`` is the relation as written
    by the component (``"h1 + h2 < tan(theta)"``), ``reason`` why it must hold.

    Declared with :meth:`Component.constraint`; checked there with the declared values,
    and by the compiled Model whenever values enter (ltdmodel.modelling.constraints)."""

    lhs: ca.SX
    rhs: ca.SX
    strict: bool
    text: str
    reason: str
    owner: "Component" = field(default=None, repr=False)

    def holds(self, lhs, rhs):
        """Whether the relation holds for these side values (NaN never does)."""
        return bool(lhs < rhs) if self.strict else bool(lhs <= rhs)

    def message(self, lhs, rhs, assignments):
        """The error text for side values ``lhs``, ``rhs`` and the parameters'
        ``assignments`` (list of (name, value, unit))."""
        given = ", ".join(f"{n} = {_fmt(v, u)}" for n, v, u in assignments)
        op = "<" if self.strict else "<="
        relation = self.text.split()
        if ">" in relation or ">=" in relation:  # written as a > b: show the sides so
            lhs, rhs, op = rhs, lhs, op.replace("<", ">")
        return (f"{self.owner._where()}: {self.text} does not hold with {given} "
                f"({lhs:.6g} is not {op} {rhs:.6g}): {self.reason}")


class LazyText:
    """A label written when first shown (``str(make())``, at most ``limit`` characters):
    printing an expression costs about as much as building it, and labels are read only
    by error messages."""

    __slots__ = ("_make", "_text", "_limit", "exprs")

    def __init__(self, make, limit=None, exprs=None):
        # exprs: the expressions ``make`` prints (``make(*exprs)``), kept so that an
        # instance bound to a prototype (ltdmodel.modelling.instances) prints its own
        self._make, self._text, self._limit, self.exprs = make, None, limit, exprs

    def __str__(self):
        if self._text is None:
            if self.exprs is None:
                self._text, self._make = str(self._make())[:self._limit], None
            else:  # make kept: it prints an instance's exprs too
                self._text = str(self._make(*self.exprs))[:self._limit]
        return self._text

    def like(self, exprs):
        """This label's text for other expressions (an instance's: ``make(*exprs)``)."""
        return LazyText(self._make, self._limit, exprs)

    def __format__(self, spec):
        return format(str(self), spec)

    def __repr__(self):
        return repr(str(self))


def _shown(eq):
    return eq


def _shown_sides(lhs, rhs):
    return f"{lhs} == {rhs}"


@dataclass
class Equation:
    residual: ca.SX  # residual == 0
    label: object  # str or LazyText
    owner: "Component" = field(default=None, repr=False)


class Connector:
    """Base of the connectors of every physical domain: one across (potential) variable,
    equal in a connection, and one through (flow) variable, positive into the component,
    summing to zero in a connection (Modelica's connector semantics).

    A domain's connector sets the class attributes ``domain`` (its name: only connectors
    of one domain connect), ``across`` and ``through`` (the attribute names of the two
    variables), ``kind`` (what error messages call it: "flange", "port") and ``flows``
    (what the through variables are, for the connection equation's label), declares its
    two variables in ``__init__`` and may override :meth:`check_set` to refuse a connection
    set its domain cannot integrate.
    """

    domain = "translational"
    across = "v"
    through = "f"
    kind = "flange"
    flows = "forces"

    def __init__(self, owner, name, description=""):
        self.owner = owner
        self.name = name
        self.description = description

    @property
    def path(self):
        return f"{self.owner.path}.{self.name}"

    def across_variable(self):
        return getattr(self, self.across)

    def through_variable(self):
        return getattr(self, self.through)

    @classmethod
    def check_set(cls, group):
        """Raise a ModelError if the connected set ``group`` (a list of connectors of this
        class, one for an unconnected connector) cannot be integrated; called by compile's
        connect pass for every set."""

    def __repr__(self):
        return f"{type(self).__name__}({self.path})"


class Flange(Connector):
    """Longitudinal connector: across variable ``v`` (m/s), through variable ``f`` (N)."""

    def __init__(self, owner, name, description=""):
        super().__init__(owner, name, description)
        self.v = owner.algebraic(f"{name}.v", 0.0, "m/s", f"velocity of flange {name}")
        self.f = owner.algebraic(f"{name}.f", 0.0, "N", f"force on {owner.name} at {name}")


class Component:
    """Base of every component.  Subclasses declare everything in ``__init__``.

    ``name`` must be a Python identifier; the full name of anything declared is the
    dotted path from the root (``train.wagon12.gear.force``).
    """

    #: IDAS options (``ltdmodel.simulate``'s keywords) a system compiled from this component
    #: as its root integrates with unless the caller gives its own: compile() copies them
    #: into the Model's ``solver_defaults`` (a numerical property of the model's equations,
    #: e.g. the pneumatic brake's, components.brakes.pneumatic.system.SOLVER_DEFAULTS)
    solver_defaults = types.MappingProxyType({})

    def __init__(self, name):
        check_name(name, type(self).__name__)
        self.name = name
        self.parent = None
        self._parameters = {}
        self._variables = {}
        self._flanges = {}
        self._outputs = {}
        self._children = {}
        self._equations = []
        self._constraints = []  # Constraint: relations among parameters
        self._connections = []  # tuples of Flange
        self._names = set()  # every name claimed, and the flange prefix of flange variables

    # -- naming -------------------------------------------------------------------------
    @property
    def path(self):
        return self.name if self.parent is None else f"{self.parent.path}.{self.name}"

    def _where(self):
        return f"{type(self).__name__} '{self.path}'"

    def _claim(self, name, what):
        """One namespace per component: parameters, variables (and the flange prefixes
        of flange variables), flanges, outputs and children."""
        if name in self._names:
            raise ModelError(f"{self._where()}: duplicate name '{name}' ({what})")
        # kept as it grows (building the union per declaration cost ~80 us each)
        self._names.update((name, name.split(".")[0]))

    # -- declarations -------------------------------------------------------------------
    def parameter(self, name, value, unit, description, lower=None, upper=None, *,
                  positive=False):
        """Declare a parameter and return its symbol.  ``value`` is checked against
        the bounds here and again whenever values enter the compiled model (``params=``,
        sensitivities, fits, sweeps).  ``lower``, ``upper``: closed bounds (``lower=0.0``:
        non-negative); ``positive=True``: the open bound ``value > 0``.  A parameter's own
        range is said with its bounds, a relation among parameters with
        :meth:`constraint` (docs/architecture.md, "Constraints").

        ``value`` may instead be the symbol of a parameter declared elsewhere (say, one
        friction coefficient shared by every coupling of a train): it is then used as
        it is, and its owner must be part of the compiled model."""
        shared = shared_parameter(value)
        if shared is not None:
            return shared.symbol
        self._claim(name, "parameter")
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ModelError(
                f"{self._where()}: parameter '{name}' must be a number, got {value!r}"
            ) from None
        if positive:
            if lower is not None:
                raise ModelError(f"{self._where()}: parameter '{name}': give lower= or "
                                 "positive=True, not both")
            lower = 0.0
        p = Parameter(name, ca.SX.sym(f"{self.name}.{name}"), value, unit, description,
                      lower, upper, self, lower_open=positive)
        p.check(value, self._where())
        self._parameters[name] = p
        register(p)
        return p.symbol

    def state(self, name, start, unit, description, nominal=1.0):
        """Declare a differential state; use ``der(x)`` in equations."""
        self._claim(name, "state")
        sym = ca.SX.sym(f"{self.name}.{name}")
        v = Variable(name, sym, "state", float(start), unit, description, float(nominal), self,
                     ca.SX.sym(f"der({self.name}.{name})"))
        self._variables[name] = v
        register(v)
        return sym

    def algebraic(self, name, start, unit, description):
        """Declare an algebraic variable (compile() eliminates it where it can)."""
        self._claim(name, "algebraic")
        sym = ca.SX.sym(f"{self.name}.{name}")
        self._variables[name] = Variable(name, sym, "algebraic", float(start), unit,
                                         description, 1.0, self)
        return sym

    def add_flange(self, name, description=""):
        return self.add_connector(Flange, name, description)

    def add_connector(self, connector_class, name, description="", **options):
        """Declare a connector of any domain (a :class:`Connector` subclass, e.g. a
        pneumatic port) and return it; ``options`` go to its constructor."""
        self._claim(name, connector_class.kind)
        fl = connector_class(self, name, description, **options)
        self._flanges[name] = fl
        return fl

    def equation(self, eq, rhs=None, label=None):
        """Add ``lhs == rhs`` (pass the CasADi expression ``a == b``, or ``lhs, rhs``)."""
        if rhs is not None:
            lhs, rhs = ca.SX(eq), ca.SX(rhs)
            residual = lhs - rhs
            text = label or LazyText(_shown_sides, 120, (lhs, rhs))
        else:
            if isinstance(eq, bool) or not isinstance(eq, ca.SX):
                raise ModelError(
                    f"{self._where()}: an equation must be a CasADi expression 'a == b', "
                    f"got {eq!r} (both sides constant?)"
                )
            text = label or LazyText(_shown, 120, (eq,))
            if eq.is_scalar() and eq.is_op(ca.OP_EQ):  # the usual case, without indexing
                self._add_residual(eq.dep(0) - eq.dep(1), text)
                return
            parts = []
            for k in range(eq.numel()):
                e = eq[k]
                if not e.is_op(ca.OP_EQ):
                    raise ModelError(
                        f"{self._where()}: equation {str(text)[:80]} is not of the form "
                        "'a == b'")
                parts.append(e.dep(0) - e.dep(1))
            residual = ca.vertcat(*parts)
        if residual.numel() == 1:
            self._add_residual(residual, text)
            return
        for k in range(residual.numel()):
            self._add_residual(residual[k], LazyText(lambda k=k: f"{text} [{k}]", 120))

    def _add_residual(self, r, label):
        """One scalar equation ``r == 0`` (a constant residual is a trivial equation)."""
        if r.is_constant():
            raise ModelError(
                f"{self._where()}: equation {str(label)[:80]} is trivial (its residual is "
                f"the constant {float(r)})"
            )
        self._equations.append(Equation(r, label if isinstance(label, LazyText)
                                        else label[:120], self))

    def output(self, name, expr, unit, description):
        """Declare an observed quantity, e.g. a coupler force (evaluated after a run)."""
        self._claim(name, "output")
        self._outputs[name] = (expr if isinstance(expr, ca.SX) else ca.SX(expr), unit,
                               description)
        return expr

    def constraint(self, relation, message):
        """Declare a relation among parameters that must hold, e.g.
        ``self.constraint(h1 + h2 < ca.tan(theta),
        "h1 + h2 < tan(theta): the wedge would be self-locking")``.

        ``relation``: a CasADi comparison (``<``, ``<=``, ``>``, ``>=``) of expressions in
        parameter symbols (this component's or shared ones) and numbers; ``message``: the
        relation as text, ": ", and why it must hold.  Checked here with the declared
        values (a ModelError naming the component, the parameters and their values), and
        by the compiled Model wherever values enter: ``simulate(params=...)``,
        ``sensitivities(values=...)``, fits, and the bounds of optimisers
        (:meth:`ltdmodel.compiler.model.Model.parameter_bounds`)."""
        if not (isinstance(relation, ca.SX) and relation.is_scalar()
                and (relation.is_op(ca.OP_LT) or relation.is_op(ca.OP_LE))):
            raise ModelError(f"{self._where()}: constraint {message!r} must be a comparison "
                             f"a < b or a <= b of parameter expressions, got {relation!r}")
        params = []
        for s in ca.symvar(relation):
            p = _PARAMETERS.get(s.element_hash())
            if p is None:
                raise ModelError(f"{self._where()}: constraint {message!r} uses '{s.name()}', "
                                 "which is not a declared parameter")
            params.append(p)
        text, _, reason = message.partition(": ")
        c = Constraint(relation.dep(0), relation.dep(1), relation.is_op(ca.OP_LT),
                       text.strip(), reason.strip() or "it must hold", self)
        f = ca.Function("constraint", [p.symbol for p in params], [c.lhs, c.rhs])
        lhs, rhs = (float(v) for v in f(*[p.value for p in params]))
        if not c.holds(lhs, rhs):
            raise ConstraintError(c.message(lhs, rhs, [(p.name, p.value, p.unit) for p in params]),
                                  constraint=c, parameters=[p.name for p in params])
        self._constraints.append(c)

    def check(self, ok, parameter, message):
        """Raise a ModelError naming this component and ``parameter`` unless ``ok``."""
        if not ok:
            raise ModelError(f"{self._where()}: parameter '{parameter}' {message}")

    # -- read-only views (what compile() and tools read) ---------------------------------
    def declared_parameters(self):
        """This component's own parameters, name -> Parameter (read-only)."""
        return types.MappingProxyType(self._parameters)

    def declared_variables(self):
        """This component's own states and algebraic variables, name -> Variable."""
        return types.MappingProxyType(self._variables)

    def declared_flanges(self):
        """This component's own connectors (flanges and the ports of other domains),
        name -> Connector."""
        return types.MappingProxyType(self._flanges)

    def declared_equations(self):
        """This component's own equations (residual == 0), in the order added."""
        return tuple(self._equations)

    def declared_outputs(self):
        """This component's own outputs, name -> (expression, unit, description)."""
        return types.MappingProxyType(self._outputs)

    def declared_connections(self):
        """The connect() calls made by this component, each a tuple of Connectors."""
        return tuple(self._connections)

    def declared_constraints(self):
        """This component's own relations among parameters (Constraint), in order."""
        return tuple(self._constraints)

    def declared_children(self):
        """This component's direct sub-components, name -> Component."""
        return types.MappingProxyType(self._children)

    # -- composition --------------------------------------------------------------------
    def add(self, child):
        """Add a sub-component and return it."""
        if not isinstance(child, Component):
            raise ModelError(f"{self._where()}: add() takes a Component, got {child!r}")
        if child.parent is not None:
            raise ModelError(
                f"{self._where()}: '{child.name}' already belongs to '{child.parent.path}'"
            )
        if child is self:
            raise ModelError(f"{self._where()}: a component cannot contain itself")
        self._claim(child.name, "child")
        child.parent = self
        self._children[child.name] = child
        return child

    def connect(self, *flanges):
        """Connect connectors of one domain of this component or its descendants: equal
        across variables (velocities, pressures), through variables (forces, mass flows)
        summing to zero.  An unconnected connector carries no flow."""
        if len(flanges) < 2:
            raise ModelError(f"{self._where()}: connect() needs at least two flanges")
        seen = set()
        for fl in flanges:
            if not isinstance(fl, Connector):
                raise ModelError(f"{self._where()}: connect() takes flanges, got {fl!r}")
            if id(fl) in seen:
                raise ModelError(f"{self._where()}: {fl.kind} '{fl.path}' is connected to itself")
            seen.add(id(fl))
            if fl.domain != flanges[0].domain:
                first = flanges[0]
                raise ModelError(
                    f"{self._where()}: connect() joins connectors of one domain: "
                    f"'{first.path}' is {first.domain} ({type(first).__name__}), "
                    f"'{fl.path}' {fl.domain} ({type(fl).__name__})")
            node = fl.owner
            while node is not None and node is not self:
                node = node.parent
            if node is None:
                raise ModelError(
                    f"{self._where()}: {fl.kind} '{fl.path}' is not part of this component; "
                    "add its owner first"
                )
        for fl in flanges:  # a flange may refuse partners (a coupling wired backwards)
            check = getattr(fl, "check_connection", None)
            if check is not None:
                check(flanges)
        self._connections.append(tuple(flanges))

    def __getattr__(self, name):
        # children and flanges by attribute: train.wagon12.gear
        d = self.__dict__
        for table in ("_children", "_flanges"):
            if table in d and name in d[table]:
                return d[table][name]
        raise AttributeError(f"{type(self).__name__} '{d.get('name', '?')}' has no '{name}'")

    def walk(self):
        """This component and its descendants, depth first in the order added."""
        yield self
        for child in self._children.values():
            yield from child.walk()

    def __repr__(self):
        return f"{type(self).__name__}({self.path!r})"


class System(Component):
    """A composite with no equations of its own: add children, connect them."""
