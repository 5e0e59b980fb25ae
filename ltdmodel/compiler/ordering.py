"""The order of the states: what IDAS's Newton matrix ``cj I - J`` is laid out in, and so
what csparse factorises it in (CasADi's csparse plugin keeps the natural order, with
pivots on the diagonal as its small pivot tolerance keeps them).

Flatten's depth-first order keeps the Jacobian banded along a train; within the band an
elimination fills in every later unknown a row or column reaches.  So the states are
reordered by a minimum degree elimination on the structural pattern of ``d ode / d x``
(symmetrised), whose candidates are only the first :data:`WINDOW` states not yet ordered
in flatten's order: the band is kept (a state moves a few places at most), and within it
the states a neighbour reads go after the ones only their own component reads.  On the
212-vehicle pneumatic train this takes the pattern's L + U from 27,833 to 22,130
non-zeros and csparse's factorisation by a sixth (benchmarks/bench_idas_rest.py, part
``ordering``; docs/architecture.md section 5, "The states' order for the sparse LU").

A change of the order changes the arithmetic's rounding only (the same equations, the
same unknowns).  The algebraic unknowns keep their order, after the states.
"""

import casadi as ca
import numpy as np

#: states of flatten's order a step of the elimination may choose from
WINDOW = 16


def windowed_minimum_degree(rows, cols, n, window=None):
    """The elimination order (a permutation of ``range(n)``) of the symmetric pattern
    given by the entries ``rows``, ``cols``: at each step the state of least degree in
    the elimination graph among the first ``window`` not yet eliminated, ties to the
    first (``window`` None: :data:`WINDOW`; 1: flatten's order)."""
    window = WINDOW if window is None else window
    adj = [set() for _ in range(n)]
    for i, j in zip(rows, cols):
        if i != j:
            adj[i].add(j)
            adj[j].add(i)
    left = list(range(n))  # not yet eliminated, in flatten's order: the window is its head
    order = []
    for _ in range(n):
        degrees = [len(adj[c]) for c in left[:window]]
        v = left.pop(degrees.index(min(degrees)))  # the first of equals
        av = adj[v]
        for u in av:  # v's neighbours become a clique: the fill of eliminating v
            au = adj[u]
            au |= av
            au.discard(u)
            au.discard(v)
        order.append(v)
    return np.array(order, dtype=int)


def state_order(ode, x, pattern=None):
    """The order of the states ``x`` (SX column) by :func:`windowed_minimum_degree` of
    the pattern of ``jacobian(ode, x)`` (``pattern``, if already known)."""
    n = x.numel()
    if n < 2:
        return np.arange(n)
    if pattern is None:
        pattern = ca.jacobian_sparsity(ode, x)
    rows, cols = pattern.get_triplet()
    return windowed_minimum_degree(rows, cols, n)
