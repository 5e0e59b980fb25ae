"""Pass 4, explicit definitions: equations ``z = expr`` (z an unknown not in expr),
including ``der(x) = expr``, are taken as definitions and substituted away in dependency
order, so that connection equalities never reach IDAS; definitions on a cycle stay
implicit equations.  A row is read as ``A - B``, ``A + B`` or ``+-var`` first and only
then, if that defines nothing new, as a longer sum solved for one of its lone-variable
terms (the force balance of a flange that three or more forces act on), so models whose
rows all resolve the first way are compiled exactly as before.
"""

from collections import defaultdict
from dataclasses import dataclass
from itertools import chain

import casadi as ca


def _signed_var(e, var_of):
    """(index, sign) if e is a variable or its negation, else (None, 0)."""
    op = e.op()  # one call where is_symbolic, is_op and dep are one each
    if op == ca.OP_PARAMETER:
        return var_of(e), 1.0
    if op == ca.OP_NEG:
        d = e.dep(0)
        if d.op() == ca.OP_PARAMETER:
            return var_of(d), -1.0
    return None, 0.0


def _signed_terms(r, sign=1.0):
    """``r`` as a list of (sign, term) with r = sum sign * term, through +, - and
    negation (the terms themselves are not opened further)."""
    if r.is_op(ca.OP_NEG):
        return _signed_terms(r.dep(0), -sign)
    if r.is_op(ca.OP_ADD) or r.is_op(ca.OP_SUB):
        return (_signed_terms(r.dep(0), sign)
                + _signed_terms(r.dep(1), sign if r.is_op(ca.OP_ADD) else -sign))
    return [(sign, r)]


def _sum_candidates(r, var_of):
    """Ways to read a sum of three or more terms ``r == 0`` as ``var = expr``: a term
    that is a lone variable, the others its definition.  A flange connected to three
    or more forces (a vehicle body with its brake, traction and track force) sums
    them in one such row."""
    terms = _signed_terms(r)
    if len(terms) < 3:
        return
    for k, (sk, term) in enumerate(terms):
        j, s = _signed_var(term, var_of)
        if j is None:
            continue
        rest = ca.SX(0)
        for n, (sn, other) in enumerate(terms):
            if n != k:
                rest = rest + sn * other
        # sk*s*var + rest = 0 -> var = -(sk*s) * rest   (sk, s = +-1)
        yield j, -(sk * s) * rest


def _two_term_candidates(r, var_of):
    """Ways to read ``r == 0`` as ``var = expr`` for r = A - B, A + B or +-var."""
    i, s = _signed_var(r, var_of)
    if i is not None:
        return [(i, ca.SX(0))]
    op = r.op()
    if op == ca.OP_NEG:  # CasADi folds (-a) - b into -(a + b)
        return _two_term_candidates(r.dep(0), var_of)
    if op == ca.OP_SUB or op == ca.OP_ADD:
        other_sign = 1.0 if op == ca.OP_SUB else -1.0
        terms = (r.dep(0), r.dep(1))
        out = []
        for mine, other in ((0, 1), (1, 0)):
            j, s = _signed_var(terms[mine], var_of)
            if j is not None:
                # s*var (+/-) other = 0 with A - B: var = B/s ; A + B: var = -B/s
                # s*var - B = 0 -> var = s*B ;  s*var + B = 0 -> var = -s*B (s = +-1)
                e = terms[other]
                out.append((j, e if s * other_sign > 0 else -e))
        return out
    return []


def expressions_function(exprs, var):
    """``[var.vector] -> [exprs]`` (free symbols allowed: the parameters, time), or None if
    the variables are not an input CasADi takes (a symbol twice).  Its graph is sorted once
    for what the expressions read (:func:`variables_read`) and for the substitution of the
    definitions of one depth into those of the next (a call: what ``casadi.substitute``
    does after its own sort, the same nodes)."""
    try:
        return ca.Function("candidates", [var.vector], [ca.vertcat(*exprs)],
                           {"allow_free": True, "max_io": 0})
    except RuntimeError:
        return None


def variables_read(exprs, var, f=None):
    """The variable indices (of ``var``) that each of the SX scalars ``exprs`` reads, from
    one sweep of the dependency pattern of them all instead of a ``symvar`` (a walk and a
    list of symbols) per expression (``f``: their :func:`expressions_function`, if made).
    The pattern is structural, every operation reading all its operands: it holds exactly
    the variables ``symvar`` finds (a call reads what the called function's own pattern
    says it reads)."""
    if not exprs:
        return []
    sp = (f.jac_sparsity(0, 0) if f is not None
          else ca.jacobian_sparsity(ca.vertcat(*exprs), var.vector)).T  # a column each
    colind, row = sp.colind(), sp.row()
    return [set(row[colind[c]:colind[c + 1]]) for c in range(len(exprs))]


@dataclass
class Definitions:
    """``defs``: defined index -> (expression, row of the remaining equations), the
    expressions with aliases substituted but not each other; ``resolved``: defined index
    -> expression in the unknowns only; ``keep``: rows that stay implicit; ``G`` and
    ``labels``: those rows, definitions substituted; ``reads``: defined index -> the
    other definitions its expression reads; ``Z`` and ``E``: the defined symbols and their
    resolved expressions as two columns (in ``resolved``'s order)."""

    defs: dict
    resolved: dict
    keep: list
    G: ca.SX
    labels: list
    reads: dict
    Z: ca.SX = None
    E: ca.SX = None


def find_definitions(var, al):
    """Pick, order and resolve the explicit definitions among ``al.rows``."""
    nS = var.nS
    defs = {}  # unknown index -> (expression, equation position)
    reads = {}  # unknown index -> the unknowns and others its definition reads
    used = set()
    Rs = al.rows
    # a row is read as A - B, A + B or +-var first; only if that defines nothing new, as a
    # longer sum solved for one of its lone-variable terms (built only when asked for)
    two = [_two_term_candidates(r, var.of) for r in Rs]
    cands = [e for cs in two for _, e in cs]
    f = expressions_function(cands, var) if cands else None
    read_of = iter(variables_read(cands, var, f))
    at = iter(range(len(cands)))
    pos = {}  # defined index -> the position of its expression among ``cands``
    for k, r in enumerate(Rs):
        first = [(i, e, next(read_of), next(at)) for i, e in two[k]]
        for i, expr, read, p in chain(first, ((i, e, None, None)
                                              for i, e in _sum_candidates(r, var.of))):
            if i is None or i < nS or i in defs or i in al.alias_of:
                continue
            if read is None:  # one walk of the expression for both questions below
                read = {var.index.get(s.element_hash()) for s in ca.symvar(expr)}
            if i in read:  # z = expr(z) is no definition
                continue
            defs[i], reads[i] = (expr, k), read
            if p is not None:
                pos[i] = p
            used.add(k)
            break
    # order definitions so each refers only to already-resolved ones; cycles stay implicit
    deps = {i: reads[i] & defs.keys() for i in defs}
    order, ready = [], [i for i in defs if not deps[i]]
    users = defaultdict(list)
    for i, ds in deps.items():
        for d in ds:
            users[d].append(i)
    remaining = {i: len(ds) for i, ds in deps.items()}
    depth = {}  # each ordered definition's longest chain of reads (chain_depths), in order
    while ready:
        i = ready.pop()
        order.append(i)
        depth[i] = 1 + max((depth[j] for j in deps[i]), default=-1)
        for u in users[i]:
            remaining[u] -= 1
            if remaining[u] == 0:
                ready.append(u)
    for i in set(defs) - set(order):  # on a cycle: keep as an implicit equation
        used.discard(defs.pop(i)[1])
    deps = {i: deps[i] & defs.keys() for i in defs}
    # resolve depth by depth: a definition reads only definitions of smaller depth, so one
    # substitution of those (already resolved) resolves its depth, each expression replayed
    # once (casadi.substitute_inplace would be one sweep but crashes on call nodes, box
    # tables); every definition is then one node wherever it is read
    # (Z picked out of the variables' column and E grown a depth's column at a time: a
    # vertcat of thousands of SX objects costs about 2 us each)
    resolved = {}
    if defs:
        keys = [[] for _ in range(max(depth.values()) + 1)]
        for i in defs:
            keys[depth[i]].append(i)
        # the depth above 0 with the most definitions (at 848 vehicles depth 1, 537,658
        # instructions of the 853,138 of the candidates) by a call of the candidates'
        # Function, whose graph is sorted already; the others by a substitute of their own
        big = max(range(1, len(keys)), key=lambda d: len(keys[d]), default=None)
        Z, E = [], ca.SX(0, 1)
        for d, ks in enumerate(keys):
            if d == big and f is not None and all(i in pos for i in ks):
                known = ca.substitute(var.vector, var.vector[Z], E)
                col = f.call([known], True, False)[0][[pos[i] for i in ks]]
            else:
                col = ca.vertcat(*[defs[i][0] for i in ks])
                if d:
                    col = ca.substitute(col, var.vector[Z], E)
            resolved.update(zip(ks, ca.vertsplit(col)))
            Z += ks
            E = ca.vertcat(E, col)
        Z = var.vector[Z]

    keep = [k for k in range(len(Rs)) if k not in used]
    G = ca.vertcat(*[Rs[k] for k in keep]) if keep else ca.SX(0, 1)
    labels = [al.labels[k] for k in keep]
    if resolved:
        G = ca.substitute(G, Z, E)
    return Definitions(defs, resolved, keep, G, labels, deps, *((Z, E) if resolved else ()))


def chain_depths(deps):
    """Each definition's longest chain of reads (``deps``: definition -> the definitions
    it reads, acyclic): 0 for one that reads none."""
    depth = {}
    for start in deps:
        stack = [start]
        while stack:
            i = stack[-1]
            todo = [j for j in deps[i] if j not in depth]
            if todo:
                stack.extend(todo)
                continue
            stack.pop()
            depth[i] = 1 + max((depth[j] for j in deps[i]), default=-1)
    return depth


def substitution_passes(deps):
    """How many passes ``E = substitute(E, Z, E)`` resolve definitions that read each
    other (``deps``: definition -> the definitions it reads, acyclic): a pass replaces
    every definition read by its current expression, so after ``m`` passes an expression
    reads a definition only at the end of a chain of ``2**m`` reads; the passes stop when
    none is that long.  Counting them from the graph spares the test
    ``depends_on(E, Z)`` before each pass (a walk of the whole graph each)."""
    longest = max(chain_depths(deps).values(), default=0)
    passes = 0
    while 2 ** passes <= longest:
        passes += 1
    return passes
