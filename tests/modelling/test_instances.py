"""Instances bound to a prototype (ltdmodel.modelling.instances): the component its
constructor would build under the instance's name, on its own symbols, without running
the constructor; a train built so is the train built by the plain code (tests/components/
test_component_templates.py compares whole small trains; here the 212-vehicle study's)."""

from pathlib import Path

import casadi as ca
import pytest
from ltdmodel.components.train.brake_commands import BrakeCommand as C
from ltdmodel.components.train.train import Train
from ltdmodel.studies.rigs import build_train

import ltdmodel as ltd
from ltdmodel.modelling.component import Component, der, time
from ltdmodel.modelling.instances import Prototypes, bind_now, instance_of
from ltdmodel.modelling.templates import direct_building
from ltdmodel.modelling.translational import Compliant, Fixed, Mass, Spring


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


class Oscillator(Component):
    """A composite: a mass on a spring, connected inside; its own parameter, equation and
    output read its children's symbols; attributes name a child and a child's flange."""

    def __init__(self, name, m, c):
        super().__init__(name)
        mass = self.add(Mass("m", m))
        spring = self.add(Spring("s", c, s_rel0=0.01))
        self.connect(spring.flange_a, mass.flange_a)
        gain = self.parameter("gain", 2.0, "-", "output gain")
        e = self.state("e", 0.0, "J", "work of the spring")
        self.equation(der(e) == spring.f * spring.v_rel)
        self.output("stretch", gain * spring.s_rel, "m", "scaled stretch")
        self.mass, self.anchor, self.parts = mass, spring.flange_b, (spring.s_rel, mass.v)


def oscillators(protos):
    """A ground and three oscillators on it, each from ``protos`` (one key)."""
    sys = Component("sys")
    ground = sys.add(Fixed("ground"))
    units = [sys.add(protos.build("osc", f"o{i}", lambda i=i: Oscillator(f"o{i}", 10.0, 1e3)))
             for i in range(3)]
    sys.connect(ground.flange, *[u.anchor for u in units])
    return sys, units


def test_a_composite_instance_is_what_its_constructor_builds():
    """Children, their connections among themselves and the attributes naming them are
    the instance's own; the compiled system is the plainly built one, byte for byte."""
    sys, units = oscillators(Prototypes())
    o0, o2 = units[0], units[2]
    assert o2.m is not o0.m and o2.m.parent is o2 and o2.mass is o2.m
    assert o2.anchor is o2.s.flange_b and o2.anchor.owner is o2.s
    assert o2.declared_connections() == ((o2.s.flange_a, o2.m.flange_a),)
    assert o2.parts[0].element_hash() == o2.s.s_rel.element_hash() != o0.s.s_rel.element_hash()
    assert ca.depends_on(o2.declared_outputs()["stretch"][0], o2.s.s_rel)
    assert der(o2.declared_variables()["e"].symbol).name() == "der(o2.e)"
    assert o2.m.v.name() == "m.v"  # a child's symbols carry its own name, kept
    assert [str(e.label) for e in o2.declared_equations()] == [
        str(e.label).replace("o0.", "o2.") for e in o0.declared_equations()]

    def compiled(system):
        m = ltd.compile(system)
        return (m.residual_function().serialize(), m.observable_function().serialize(),
                m.state_names, m.alg_labels, list(m.state_start), m.parameter_names)

    bound = compiled(sys)
    with direct_building():
        plain = compiled(oscillators(Prototypes())[0])
    assert bound == plain


def test_a_prototype_is_bound_as_its_constructor_left_it():
    """Prototypes binds a key's first component at once: what the caller changes in it
    afterwards (a pipe segment's joint replaces an equation in place) is not copied."""
    protos = Prototypes()
    first = protos.build("spring", "s1", lambda: Spring("s1", 1e5))
    first._equations[-1] = first._equations[-1].__class__(
        first.f - 7 * first.s_rel, "rewired", first)
    second = protos.build("spring", "s2", lambda: Spring("s2", 1e5))
    assert serialised(second) == serialised(Spring("s2", 1e5))


def test_what_cannot_be_an_instance_is_refused():
    x = ca.SX.sym("x")
    proto = Forced("p", x, 1e4)
    bind_now(proto, [x])
    with pytest.raises(ltd.ModelError, match=r"^instance_of: Forced 'p' takes 1 arguments, "
                       r"got 0$"):
        instance_of(proto, "q")
    with pytest.raises(ltd.ModelError, match=r"name '2s' is not a valid identifier"):
        instance_of(Spring("s3", 1e5), "2s")


def model_text(build):
    """What compile() makes of ``build()``, serialised (the bound and the plain code's)."""
    m = ltd.compile(build())
    return (m.residual_function().serialize(), m.observable_function().serialize(),
            m.state_names, m.alg_labels, list(m.state_start), list(m.state_nominal),
            list(m.alg_start), m.parameter_names, m.observable_names,
            [(p.value, p.lower, p.upper, p.lower_open, p.unit) for p in m.parameters],
            [(c.text, c.reason) for c in m.constraints])


TYPES = ["HXD1", "C80", "C80", "HXD1", "C80", "C80", "TAIL"]
CONSISTS = Path(__file__).resolve().parents[2] / "studies" / "consists"
PNEUMATIC_TRAINS = {
    "leaking": lambda: Train.from_types(TYPES, brake="pneumatic",
                                        params={"pipe_leakage": 300.0}),
    "polytropic pipe": lambda: Train.from_types(TYPES, brake="pneumatic",
                                                pipe_thermal="polytropic"),
    "isothermal pipe, 3 cells": lambda: Train.from_types(
        TYPES, brake="pneumatic", pipe_thermal="isothermal", cells_per_vehicle=3),
    "brake commands, loco brake": lambda: Train.from_types(
        TYPES, brake="pneumatic", loco_brake=True, brake_commands=[
            C(1.0, "service", 50e3), C(5.0, "independent", pressure=200e3),
            C(20.0, "release"), C(45.0, "emergency")]),
    "real_train (its own types)": lambda: Train.from_toml(CONSISTS / "real_train.toml",
                                                         brake="pneumatic"),
}


@pytest.mark.parametrize("build", PNEUMATIC_TRAINS.values(), ids=PNEUMATIC_TRAINS.keys())
def test_a_pneumatic_train_is_the_plain_one(build):
    """The pneumatic brake's pipe segments, leaks and wagon brakes (composites) bound to
    prototypes: the model the plain code builds."""
    bound = model_text(build)
    with direct_building():
        plain = model_text(build)
    assert bound == plain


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


@pytest.mark.slow
def test_the_studys_pneumatic_train_is_the_plain_one():
    """The 212-vehicle study's train with the pneumatic brake (the pinned pneumatic
    results' model): the same model, byte for byte, as the plain code's."""
    bound = model_text(lambda: build_train("wedge", brake="pneumatic"))
    with direct_building():
        plain = model_text(lambda: build_train("wedge", brake="pneumatic"))
    assert bound == plain
