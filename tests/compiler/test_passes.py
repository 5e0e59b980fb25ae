"""compile()'s passes and the component declarations they read."""

import gc

import casadi as ca
import numpy as np
import pytest
from ltdmodel.components.train.train import Train
from ltdmodel.studies.rigs import build_train

import ltdmodel as ltd
from ltdmodel.compiler import PASSES, Compilation
from ltdmodel.compiler.definitions import substitution_passes
from ltdmodel.errors import ModelError
from ltdmodel.modelling import component


def test_the_symbol_index_lives_only_as_long_as_the_models():
    """der() and shared parameters find declarations through a weak index: building and
    discarding trains leaves nothing behind (the old registries grew by hundreds of
    entries per small train and were keyed by reusable node addresses)."""
    gc.collect()
    before = len(component._STATES), len(component._PARAMETERS)
    model = ltd.compile(Train.from_types(["HXD1", "C80", "C80", "TAIL"], v0=10.0))
    assert len(component._STATES) >= before[0] + model.nx
    assert len(component._PARAMETERS) > before[1]
    del model
    gc.collect()
    assert (len(component._STATES), len(component._PARAMETERS)) == before


def test_declarations_are_read_only_views():
    tr = Train.from_types(["HXD1", "C80", "TAIL"], v0=10.0)
    veh = tr.declared_children()["veh2"]
    assert "v" in veh.declared_variables()
    with pytest.raises(TypeError):
        veh.declared_variables()["w"] = None
    assert isinstance(veh.declared_equations(), tuple)
    v = veh.declared_variables()["v"]
    assert ltd.der(v.symbol) is v.derivative


def test_der_of_something_else_is_an_error():
    import casadi as ca

    with pytest.raises(ModelError, match="der\\(\\) applies to a state declared"):
        ltd.der(ca.SX.sym("x"))


@pytest.mark.parametrize("kw", [{}, {"brake": "pneumatic"}, {"tables": "box"}],
                         ids=["wedge", "pneumatic", "box-tables"])
def test_definitions_resolved_depth_by_depth_are_the_repeated_substitution(kw):
    """The definitions pass resolves each depth of definitions once (one node per
    definition wherever it is read); the repeated substitution ``E = substitute(E, Z, E)``
    it replaced made a copy of the definitions read at each pass.  Both evaluate the same
    to the last bit (NaN where the other has NaN), at the model's start and at random
    points, with fewer instructions now."""
    c = Compilation(build_train("wedge", 6, **kw))
    for name, run in PASSES:
        run(c)
        if name == "definitions":
            break
    dfn, syms = c.dfn, c.var.syms
    keys = list(dfn.defs)
    Z = ca.vertcat(*[syms[i] for i in keys])
    E = ca.vertcat(*[dfn.defs[i][0] for i in keys])
    assert substitution_passes(dfn.reads) >= 2  # chains of reads: copies made before
    for _ in range(substitution_passes(dfn.reads)):
        E = ca.substitute(E, Z, E)
    now = ca.vertcat(*[dfn.resolved[i] for i in keys])
    free = ca.symvar(ca.vertcat(now, E))
    before, after = (ca.Function("f", [ca.vertcat(*free)], [e]) for e in (E, now))
    assert after.n_instructions() < before.n_instructions()
    rng = np.random.default_rng(5)
    for k in range(6):
        x = rng.normal(size=len(free)) * (1 if k % 2 else 100)
        a, b = np.asarray(before(x)).ravel(), np.asarray(after(x)).ravel()
        assert a.tobytes() == b.tobytes()


def test_the_connection_equations_and_their_labels():
    """The connect pass, its residuals made over all the sets at once: each set of three
    flanges gives ``v_a - v_b``, ``v_b - v_c`` and ``f_a + f_b + f_c`` (summed left to
    right), an unconnected flange ``f``, each with the label it had when it was written
    per equation."""
    from ltdmodel.modelling.translational import Mass, Spring

    sys = ltd.System("sim")
    m = [sys.add(Mass(f"m{i}", m=1.0)) for i in range(2)]
    s = [sys.add(Spring(f"s{i}", c=1.0)) for i in range(2)]
    sys.connect(m[0].flange_b, s[0].flange_a, s[1].flange_a)
    sys.connect(s[0].flange_b, m[1].flange_a)
    sys.connect(s[1].flange_b, m[1].flange_b)
    c = Compilation(sys)
    PASSES[0][1](c)
    before = len(c.flat.eqs)
    PASSES[1][1](c)
    got = [(str(r), str(label), own) for r, label, own in c.flat.eqs[before:]]
    three = "sim.m0.flange_b, sim.s0.flange_a, sim.s1.flange_a"
    assert got[:3] == [
        ("(m0.flange_b.v-s0.flange_a.v)",
         f"connect({three}): sim.m0.flange_b.v == sim.s0.flange_a.v", "sim"),
        ("(s0.flange_a.v-s1.flange_a.v)",
         f"connect({three}): sim.s0.flange_a.v == sim.s1.flange_a.v", "sim"),
        ("((m0.flange_b.f+s0.flange_a.f)+s1.flange_a.f)",
         f"connect({three}): sum of forces == 0", "sim")]
    assert got[-1] == ("m0.flange_a.f", "unconnected flange sim.m0.flange_a: f == 0", "m0")
    assert len(got) == 3 + 2 + 2 + 1
