"""The group-by-type pass's structure keys (ltdmodel.compiler.grouping): a unit's template
is found from CasADi's print of its algorithm, which must partition the units exactly as
their instruction lists do, and give the same templates as the pass did before it
(issue 23: the pass's cost per instance)."""

import hashlib

import casadi as ca
import pytest
from ltdmodel.studies.rigs import build_train

import ltdmodel as ltd
from ltdmodel.compiler import grouping, ordering

TRAINS = {
    "wedge": lambda: build_train("wedge", 6),
    "lookup": lambda: build_train("lookup", 6),
    # two pipe cells per vehicle, the default when its templates and digests were pinned
    # (one since issue 22's cost session): these pin the passes, not the pipe's resolution
    "pneumatic": lambda: build_train("wedge", 6, brake="pneumatic", cells_per_vehicle=2),
    "box-tables": lambda: build_train("wedge", 6, tables="box"),
}


@pytest.mark.parametrize("train", list(TRAINS))
def test_printed_keys_partition_the_units_as_their_instruction_lists(train, monkeypatch):
    """Every unit of the train: two units share a key exactly when their instruction
    lists (operations and wiring, constants left out) are equal, and the constants read
    at the printed constant lines are the instruction list's, bit for bit."""
    seen = []
    key = grouping._Structures.key

    def recording(self, level, free, inputs, out):
        found = key(self, level, free, inputs, out)
        f = ca.Function("u", [ca.vertcat(*inputs) if inputs else ca.SX(0, 1)], [out])
        seen.append((found[:3], level, grouping._signature(f)))
        return found

    monkeypatch.setattr(grouping._Structures, "key", recording)
    ltd.compile(TRAINS[train]()).grouped  # noqa: B018 - runs the pass
    assert len(seen) > 10
    by_key, by_sig = {}, {}
    for n, ((k, consts, calls), level, (sig, sig_consts, sig_calls)) in enumerate(seen):
        assert calls == sig_calls
        assert [c.hex() for c in consts] == [c.hex() for c in sig_consts]
        by_key.setdefault(k, set()).add(n)
        by_sig.setdefault((level, sig), set()).add(n)
    assert sorted(map(sorted, by_key.values())) == sorted(map(sorted, by_sig.values()))


#: ``model.grouped.summary()`` (template, instances, inputs, outputs, instructions,
#: level), the lifted constants and the work vector's length of each train, from the pass
#: before the printed keys (the instruction list read per unit in Python); regenerate with
#: ``g = ltd.compile(TRAINS[name]()).grouped; g.summary(), g.constants.size, g.n_work``
BEFORE = {
    "wedge": ([("Train_0", 1, 1, 1, 2, 0), ("Locomotive_0", 2, 7, 2, 368, 0),
               ("BrakeCylinder_0", 6, 27, 2, 192, 0), ("WedgeSpringGear_0", 3, 18, 3, 972, 0),
               ("WedgeSpringGear_1", 4, 18, 3, 738, 0), ("Vehicle_0", 1, 8, 1, 34, 1),
               ("Vehicle_1", 6, 9, 1, 36, 1), ("Vehicle_2", 1, 8, 1, 34, 1)], 18, 207),
    "lookup": ([("Train_0", 1, 1, 1, 2, 0), ("Locomotive_0", 2, 7, 2, 368, 0),
                ("BrakeCylinder_0", 6, 27, 2, 192, 0),
                ("LookupTableGear_0", 3, 13, 3, 999, 0),
                ("LookupTableGear_1", 4, 13, 3, 414, 0), ("Vehicle_0", 1, 8, 1, 34, 1),
                ("Vehicle_1", 6, 9, 1, 36, 1), ("Vehicle_2", 1, 8, 1, 34, 1)], 18, 196),
    "pneumatic": ([("AutomaticBrakeValve_0", 1, 16, 2, 293, 0),
                   ("Locomotive_0", 2, 7, 2, 368, 0),
                   ("DistributorValve_0", 6, 31, 8, 608, 0),
                   ("WedgeSpringGear_0", 3, 18, 3, 972, 0),
                   ("WedgeSpringGear_1", 4, 18, 3, 738, 0),
                   ("AutomaticBrakeValve_1", 1, 17, 2, 295, 0),
                   ("TailVentValve_0", 1, 0, 1, 2, 0), ("Train_0", 1, 17, 9, 42, 1),
                   ("Vehicle_0", 1, 8, 1, 34, 1), ("Volume_0", 18, 3, 1, 9, 1),
                   ("PneumaticCylinder_0", 6, 12, 2, 100, 1), ("Vehicle_1", 1, 9, 1, 36, 1),
                   ("PipeSegment_0", 1, 16, 5, 210, 2), ("PipeSegment_1", 6, 18, 6, 280, 2),
                   ("Vehicle_2", 5, 9, 1, 36, 2), ("PipeSegment_2", 1, 16, 6, 276, 2),
                   ("Vehicle_3", 1, 8, 1, 35, 2)], 0, 486),  # 487 before
    # pipe_polytropic_exponent was dropped from the heat-transfer pipe's parameters
    "box-tables": ([("Train_0", 1, 1, 1, 2, 0), ("Locomotive_0", 2, 7, 2, 368, 0),
                    ("BrakeCylinder_0", 6, 27, 2, 192, 0),
                    ("WedgeSpringGear_0", 3, 18, 3, 1099, 0),
                    ("WedgeSpringGear_1", 4, 18, 3, 829, 0), ("Vehicle_0", 1, 8, 1, 34, 1),
                    ("Vehicle_1", 6, 9, 1, 36, 1), ("Vehicle_2", 1, 8, 1, 34, 1)], 18, 207),
}


@pytest.mark.parametrize("train", list(TRAINS))
def test_the_templates_are_those_of_the_pass_before(train):
    g = ltd.compile(TRAINS[train]()).grouped
    summary, n_constants, n_work = BEFORE[train]
    assert g.summary() == summary
    assert (g.constants.size, g.n_work) == (n_constants, n_work)


def _unit(name, out, n_in):
    """(free-variable function, inputs, outputs) of a unit, as the pass makes them."""
    x = ca.SX.sym(name, n_in)
    e = out(x)
    free = ca.Function("u", [], [e], {"allow_free": True})
    return free, free.free_sx(), e


def test_units_equal_up_to_constants_share_a_key_and_keep_their_constants():
    s = grouping._Structures()
    a = s.key(0, *_unit("a", lambda x: ca.sin(x[0] * x[1]) * 3.5 + x[0], 2))
    b = s.key(0, *_unit("b", lambda x: ca.sin(x[0] * x[1]) * -1.25 + x[0], 2))
    # the same up to the order of the inputs (which the gather maps): the same template
    swapped = s.key(0, *_unit("s", lambda x: ca.sin(x[1] * x[0]) * 3.5 + x[1], 2))
    other_op = s.key(0, *_unit("c", lambda x: ca.cos(x[0] * x[1]) * 3.5 + x[0], 2))
    other_wiring = s.key(0, *_unit("d", lambda x: ca.sin(x[0] * x[1]) * 3.5 + x[1], 2))
    other_level = s.key(1, *_unit("e", lambda x: ca.sin(x[0] * x[1]) * 3.5 + x[0], 2))
    assert a[0] == b[0] == swapped[0]
    assert (a[1], b[1]) == ([3.5], [-1.25])
    assert a[3] is not None and b[3] is None  # the template's function, built once
    assert len({a[0], other_op[0], other_wiring[0], other_level[0]}) == 4


def test_units_that_call_a_function_share_a_key_only_with_the_same_function():
    """A call's instruction does not name the function called: such units are keyed by
    their serialisation, which does."""
    y = ca.SX.sym("y")
    sine = ca.Function("table", [y], [ca.sin(y)], {"never_inline": True})
    cosine = ca.Function("table", [y], [ca.cos(y)], {"never_inline": True})
    s = grouping._Structures()
    a = s.key(0, *_unit("a", lambda x: sine(x[0]) * 2, 1))
    b = s.key(0, *_unit("b", lambda x: sine(x[0]) * 2, 1))
    c = s.key(0, *_unit("c", lambda x: cosine(x[0]) * 2, 1))
    assert a[2] and b[2] and c[2]
    assert a[0] == b[0] != c[0]


def test_operations_printed_alike_are_not_taken_from_the_print():
    """``pow`` is printed for both OP_POW and OP_CONSTPOW: a unit's operation there is
    read, not assumed from a unit printed the same."""
    sure = grouping._unambiguous_ops()
    assert ca.OP_POW not in sure and ca.OP_CONSTPOW not in sure
    assert {ca.OP_MUL, ca.OP_SIN, ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT} <= sure


def _digest(text):
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def grouped_digest(g):
    """A hash of everything a GroupedDAE holds: each template's serialisation, owners,
    gather, base and level; the levels, the ode/alg indices, W's length, the constants."""
    return _digest(repr((
        [(x.name, x.template.serialize(), x.owners, x.gather.tolist(), x.base, x.level)
         for x in g.groups],
        g.levels, g.ode_index.tolist(), g.alg_index.tolist(), g.n_work,
        g.constants.tobytes().hex())))


#: (residual, observables, grouped DAE) digests of the compile passes' output before the
#: cost-per-instance work of issue 23 (the grouped DAE's is what the compiled library's key,
#: ltdmodel.codegen.library.grouped_key, hashes, the flat residual's what it hashed before
#: that); regenerate with
#: ``m = ltd.compile(TRAINS[name]()); _digest(m.residual_function().serialize()), ...``
#: after a change that is meant to change the model.  The flat residual's and observables'
#: were regenerated when the definitions were resolved depth by depth (each definition one
#: node wherever it is read, instead of a copy per substitution pass: 0.1-0.5 % fewer
#: instructions, every value the same to the bit, test_passes.py); the grouped DAE's did
#: not move
DIGESTS = {
    "wedge": ("b7e788395c36d370", "d43d932b22820264", "9776050689df2c62"),
    "lookup": ("d4220e7753e29393", "cfbb26884f9b8406", "1a9539fceec594ad"),
    # pneumatic: regenerated when pipe_polytropic_exponent became a parameter of the
    # polytropic pipe only (one parameter fewer: p and the work vector one shorter)
    "pneumatic": ("81cb1dec6c96cb82", "d8ef6c681073d492", "9ff7687eec55bbc7"),
}


#: the same digests with the states in the order of the Newton matrix's sparse LU
#: (ltdmodel.compiler.ordering, the default since issue 22's emergency target; the
#: digests above are the same model in flatten's order, window 1)
ORDERED_DIGESTS = {
    "wedge": ("647ec695d4fe97a5", "b4e76a9cf3d49701", "cfa1d89828e76a94"),
    "lookup": ("b48a2bc3b9de97d8", "24388be90300bf18", "c2c3ea2501eed585"),
    "pneumatic": ("2a51cf74779338cc", "ef98b45a206bf74b", "59e13fe5360ecd56"),
}


def digests(train):
    m = ltd.compile(TRAINS[train]())
    return (_digest(m.residual_function().serialize()),
            _digest(m.observable_function().serialize()), grouped_digest(m.grouped))


@pytest.mark.parametrize("train", list(DIGESTS))
def test_the_model_and_its_library_key_are_those_of_the_passes_before(train, monkeypatch):
    """In flatten's order (the state order's window 1) the model is the passes' before."""
    monkeypatch.setattr(ordering, "WINDOW", 1)
    assert digests(train) == DIGESTS[train]


@pytest.mark.parametrize("train", list(ORDERED_DIGESTS))
def test_the_model_in_the_state_order_of_the_sparse_lu(train):
    assert digests(train) == ORDERED_DIGESTS[train]


def _dag(e, x):
    return grouping._instruction_dag(ca.Function("u", [x], [e]))


def test_the_same_arithmetic_with_one_constant_node_for_two():
    """CasADi keeps equal constants as one node: ``x*2.5 + y*2.5`` has one constant
    instruction where ``x*2.5 + y*4`` has two; the first is the second's operations on
    its own values (inputs and constants mapped in the second's order)."""
    x = ca.SX.sym("x", 2)
    two = _dag(x[0] * 2.5 + ca.sin(x[1]) * 4.0, x)
    one = _dag(x[1] * 2.5 + ca.sin(x[0]) * 2.5, x)  # inputs swapped too
    inputs, consts = grouping._same_arithmetic(two, one)
    assert inputs == {0: 1, 1: 0}
    assert sorted(consts.values()) == [2.5, 2.5]
    # another operation, another wiring, or one input where the template reads two (its
    # Jacobian would sum the two derivatives in its own order)
    assert grouping._same_arithmetic(two, _dag(x[0] * 2.5 + ca.cos(x[1]) * 4.0, x)) is None
    assert grouping._same_arithmetic(two, _dag(ca.sin(x[1]) * 4.0 + x[0] * 2.5, x)) is None
    assert grouping._same_arithmetic(two, _dag(x[0] * 2.5 + ca.sin(x[0]) * 4.0, x)) is None
    # two constants of the template where the unit has different values: not one node
    assert grouping._same_arithmetic(one, two) is None


def _residual_and_jacobian(g, seed=3):
    import numpy as np

    x, z = ca.MX.sym("x", g.nx), ca.MX.sym("z", g.nz)
    p, t = ca.MX.sym("p", g.np), ca.MX.sym("t")
    f = ca.Function("j", [x, z, p, t], list(g.expressions(x, z, p, t, jacobian=True)))
    rng = np.random.default_rng(seed)
    out = f(rng.standard_normal(g.nx), rng.standard_normal(g.nz), rng.uniform(0.5, 2, g.np), 30.)
    return [np.asarray(ca.DM(o).nonzeros()).tobytes() for o in out], out[2].sparsity()


def test_a_brake_cylinder_with_two_equal_constants_joins_the_others(monkeypatch):
    """Seven wagons behind three locomotives: the middle wagon between the two remote ones
    is equidistant from both (the same lag), so two constants of its pipe law are one node
    and its brake cylinder's structure has one instruction fewer.  It joins the other six
    brake cylinders' template, and the grouped DAE computes the same: its residual and
    Jacobian are those of the pass without the merge, bit for bit."""
    model = ltd.compile(build_train("wedge", 7, locomotives=3))
    merged = model.grouped
    brakes = [(name, n) for name, n, *_ in merged.summary() if name.startswith("Brake")]
    assert brakes == [("BrakeCylinder_0", 7)]
    # vehicles 1, 4 and 8 are the locomotives; brk6 is the middle one's, in unit order
    assert [o for x in merged.groups for o in x.owners if o.startswith("brk")] == [
        f"brk{k}" for k in (2, 3, 5, 6, 7, 9, 10)]
    monkeypatch.setattr(grouping, "_merge_singletons", lambda pending, kinds: None)
    apart = ltd.compile(build_train("wedge", 7, locomotives=3)).grouped
    assert [x.owners for x in apart.groups if x.name.startswith("Brake")][1] == ["brk6"]
    assert _residual_and_jacobian(merged) == _residual_and_jacobian(apart)
