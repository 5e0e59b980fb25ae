"""The states' order (ltdmodel.compiler.ordering): a minimum degree elimination within a
window of flatten's order, so that the Newton matrix's natural-order sparse LU fills less;
the same model otherwise."""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from ltdmodel.studies.rigs import build_train

import ltdmodel as ltd
from ltdmodel.compiler import ordering


def test_a_star_is_eliminated_leaves_first_and_window_one_keeps_the_order():
    # a hub (0) coupled to five leaves: eliminating the hub first would fill all the
    # leaves' pairs; the leaves go first, until the hub's degree is the last leaf's (1,
    # and ties go to the first in flatten's order): no fill at all
    rows, cols = [0] * 5, [1, 2, 3, 4, 5]
    for window in (6, 3):
        assert ordering.windowed_minimum_degree(rows, cols, 6, window=window).tolist() == \
            [1, 2, 3, 4, 0, 5]
    assert ordering.windowed_minimum_degree(rows, cols, 6, window=1).tolist() == \
        list(range(6))
    # a window of 2 sees the hub and one leaf: that leaf first, each time
    assert ordering.windowed_minimum_degree(rows, cols, 6, window=2).tolist() == \
        [1, 2, 3, 4, 0, 5]
    # a chain (no fill in any order that keeps its ends last) keeps flatten's order
    rows, cols = [0, 1, 2, 3], [1, 2, 3, 4]
    assert ordering.windowed_minimum_degree(rows, cols, 5, window=5).tolist() == \
        [0, 1, 2, 3, 4]


def lu_fill(model):
    """Non-zeros of L + U of the natural-order LU (diagonal pivots) of the pattern of the
    Newton matrix cj I - J (values that cancel nowhere)."""
    import casadi as ca

    r, c = ca.jacobian_sparsity(model.ode, model.x).get_triplet()
    n = model.nx
    A = sp.csc_matrix((np.full(len(r), 1e-3), (r, c)), shape=(n, n)) + sp.eye(n, format="csc")
    lu = sla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0)
    return lu.L.nnz + lu.U.nnz - n


def test_the_pneumatic_trains_lu_fills_less_and_runs_the_same(monkeypatch):
    train = build_train("wedge", 6, brake="pneumatic")
    ordered = ltd.compile(train)
    monkeypatch.setattr(ordering, "WINDOW", 1)
    flat = ltd.compile(build_train("wedge", 6, brake="pneumatic"))
    assert sorted(ordered.state_names) == sorted(flat.state_names)
    assert ordered.state_names != flat.state_names
    assert lu_fill(ordered) < 0.9 * lu_fill(flat)
    # the same DAE: the runs agree by name within the solver's tolerance
    t = np.linspace(0.0, 2.0, 21)
    a = ltd.simulate(ordered, t, progress=False, reltol=1e-8, abstol=1e-10)
    b = ltd.simulate(flat, t, progress=False, reltol=1e-8, abstol=1e-10)
    for name in flat.state_names:
        scale = max(1.0, np.max(np.abs(b[name])))
        assert np.max(np.abs(a[name] - b[name])) < 1e-5 * scale, name
