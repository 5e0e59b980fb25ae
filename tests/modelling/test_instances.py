"""Instances bound to a prototype (ltdmodel.modelling.instances): the component its
constructor would build under the instance's name, on its own symbols, without running
the constructor; a train built so is the train built by the plain code (tests/components/
test_component_templates.py compares whole small trains; here the 212-vehicle study's)."""

import casadi as ca
import pytest
from ltdmodel.studies.rigs import build_train

import ltdmodel as ltd
from ltdmodel.modelling.component import Component, der, time
from ltdmodel.modelling.instances import Prototypes, instance_of
from ltdmodel.modelling.templates import direct_building
from ltdmodel.modelling.translational import Compliant, Mass, Spring


class Forced(Compliant):
    """A spring of a shared stiffness pushed by an argument expression."""

    def __init__(self, name, push, c):
        super().__init__(name)
        d = self.parameter("d", 2.0, "N*s/m", "damping", lower=0.0)
        c = self.parameter("c", c, "N/m", "stiffness")  # shared when c is a symbol
        # (c * 2 reads only a shared symbol: each instance has its own node of it)
        self.equation(self.f == (c * 2) * self.s_rel + d * self.v_rel + push)
        self.output("push", push, "N", "the argument")
        self.half = self.s_rel / 2


def serialised(component):
    """The component's declarations as text: names, values, expressions, labels."""
    c = component
    syms = ([p.symbol for p in c.declared_parameters().values()]
            + [v.symbol for v in c.declared_variables().values()]
            + [v.derivative for v in c.declared_variables().values() if v.derivative is not None])
    exprs = ([e.residual for e in c.declared_equations()]
             + [o[0] for o in c.declared_outputs().values()])
    free = [s for s in ca.symvar(ca.veccat(*exprs))
            if s.element_hash() not in {q.element_hash() for q in syms}]
    return (ca.Function("f", syms + free, exprs).serialize(), [s.name() for s in syms],
            [str(e.label) for e in c.declared_equations()],
            [(p.name, p.value, p.lower) for p in c.declared_parameters().values()])


def instructions(*components):
    """The number of instructions of the components' residuals together (a node two
    instances share is one instruction)."""
    r = ca.veccat(*[e.residual for c in components for e in c.declared_equations()])
    return ca.Function("f", ca.symvar(r), [r]).n_instructions()


def test_an_instance_is_what_its_constructor_builds_under_its_name():
    proto = Spring("s1", c=3e5, s_rel0=0.01)
    built = Spring("s2", c=3e5, s_rel0=0.01)
    bound = instance_of(proto, "s2")
    assert serialised(bound) == serialised(built)
    assert serialised(bound) != serialised(proto)
    # its own symbols: a state der() knows, attributes and flanges rebound
    assert der(bound.s_rel).name() == "der(s2.s_rel)"
    assert bound.declared_variables()["s_rel"].start == 0.01
    assert bound.flange_a.owner is bound and bound.flange_a.v.name() == "s2.flange_a.v"
    assert bound.s_rel.name() == "s2.s_rel" and bound.f.name() == "s2.f"


def test_shared_parameters_and_arguments_stay_the_callers():
    k = Mass("k", 1.0)  # owner of the shared stiffness
    c = k.parameter("c_shared", 1e4, "N/m", "shared stiffness")
    protos = Prototypes()
    a = protos.build("forced", "a", lambda push: Forced("a", push, c), arguments=(2 * time,))
    b = protos.build("forced", "b", lambda push: Forced("b", push, c),
                     arguments=(ca.sin(time),))
    plain = [Forced("a", 2 * time, c), Forced("b", ca.sin(time), c)]
    assert serialised(a) == serialised(plain[0]) and serialised(b) == serialised(plain[1])
    assert instructions(a, b) == instructions(*plain)
    assert "c" not in b.declared_parameters()  # the shared symbol, not a copy
    assert str(b.declared_outputs()["push"][0]) == "sin(t)"
    assert ca.depends_on(b.half, b.s_rel) and not ca.depends_on(b.half, a.s_rel)


def test_a_constant_argument_is_built_by_the_constructor():
    calls = []

    def make(push):
        calls.append(push)
        return Forced(f"f{len(calls)}", push, 1e4)

    protos = Prototypes()
    protos.build("forced", "f1", make, arguments=(ca.SX(3.0),))
    protos.build("forced", "f2", make, arguments=(ca.SX(3.0),))
    assert len(calls) == 2


def test_the_constructor_runs_once_per_key(monkeypatch):
    built = []
    init = Spring.__init__
    monkeypatch.setattr(Spring, "__init__",
                        lambda self, *a, **k: (built.append(a[0]), init(self, *a, **k))[1])
    protos = Prototypes()
    springs = [protos.build(("spring", c), f"s{i}", lambda i=i, c=c: Spring(f"s{i}", c))
               for i, c in enumerate((1e5, 1e5, 2e5, 1e5))]
    assert built == ["s0", "s2"]
    assert [s.declared_parameters()["c"].value for s in springs] == [1e5, 1e5, 2e5, 1e5]
    with direct_building():
        protos.build(("spring", 1e5), "s9", lambda: Spring("s9", 1e5))
    assert built == ["s0", "s2", "s9"]


def test_what_cannot_be_a_prototype_or_an_instance_is_refused():
    parent = Component("sys")
    parent.add(Spring("s1", 1e5))
    with pytest.raises(ltd.ModelError, match=r"^instance_of: Component 'sys' has children "
                       r"or connections of its own; only a leaf component can be a "
                       r"prototype$"):
        instance_of(parent, "sys2")
    with pytest.raises(ltd.ModelError, match=r"name '2s' is not a valid identifier"):
        instance_of(Spring("s3", 1e5), "2s")


def test_the_studys_train_is_the_plain_one():
    """The 212-vehicle study's train (couplings, vehicles and brake cylinders bound to a
    few prototypes) against the plain code's: the same flat residual and observables,
    byte for byte, and the same labels and starts."""
    def compiled():
        m = ltd.compile(build_train("wedge"))
        return (m.residual_function().serialize(), m.observable_function().serialize(),
                m.alg_labels, list(m.state_start), m.parameter_names)

    bound = compiled()
    with direct_building():
        plain = compiled()
    assert bound == plain
