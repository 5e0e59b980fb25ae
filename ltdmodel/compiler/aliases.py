"""Pass 3, aliases: equations ``a = +-b`` between two variables are merged with a signed
union-find, and every member of a class is replaced by +- its representative (a state if
the class has one).  A class holding two differential states is two inertias connected
rigidly (index 2) and is reported by name; an equation that ties two variables already
tied is redundant and reported too.
"""

from collections import defaultdict
from dataclasses import dataclass

import casadi as ca

from ltdmodel.errors import StructureError


class SignedUnionFind:
    """Classes of variables equal up to sign: node = sign * root."""

    def __init__(self, n):
        self.parent = list(range(n))
        self.sign = [1.0] * n

    def find(self, i):
        s = 1.0
        root = i
        while self.parent[root] != root:
            s *= self.sign[root]
            root = self.parent[root]
        # path compression
        node, sn = i, s
        while self.parent[node] != node:
            nxt = self.parent[node]
            nsign = self.sign[node]
            self.parent[node] = root
            self.sign[node] = sn
            sn *= nsign
            node = nxt
        return root, s

    def union(self, a, b, sign):
        """Merge a = sign * b.  Returns False if already related (redundant)."""
        ra, sa = self.find(a)
        rb, sb = self.find(b)
        if ra == rb:
            return False
        # a = sa ra, b = sb rb, a = sign b  =>  ra = sa*sign*sb rb
        self.parent[ra] = rb
        self.sign[ra] = sa * sign * sb
        return True


@dataclass
class Variables:
    """The variable index space ``[states | algebraics | derivatives]``."""

    syms: list
    names: list
    index: dict  # element_hash -> variable index
    nS: int
    nA: int

    @property
    def n(self):
        return len(self.syms)

    @property
    def vector(self):
        """Every variable's symbol as one SX column (built once)."""
        if "_vector" not in self.__dict__:
            self._vector = ca.vertcat(*self.syms) if self.syms else ca.SX(0, 1)
        return self._vector

    def of(self, e):
        """The variable index of the SX scalar ``e`` if it is a variable's symbol, else None
        (an element's hash is its node's address: no other live node has a variable's)."""
        return self.index.get(e.element_hash())


def variables(flat):
    """Number the states, algebraic variables and state derivatives of ``flat``."""
    dsyms = [v.derivative for _, v in flat.states]
    syms = [v.symbol for _, v in flat.states] + [v.symbol for _, v in flat.algs] + dsyms
    names = ([n for n, _ in flat.states] + [n for n, _ in flat.algs]
             + [f"der({n})" for n, _ in flat.states])
    return Variables(syms, names, {s.element_hash(): i for i, s in enumerate(syms)},
                     len(flat.states), len(flat.algs))


@dataclass
class Aliases:
    """What the pass found: eliminated index -> (representative, sign), the substitution
    (``alias_from`` -> ``alias_to``), every variable with it applied (``known``, a column
    over ``var.vector``), the remaining equations, aliases substituted, and ``flat``: the
    flat residuals and outputs as one Function of the variables (see :func:`flat_function`),
    or None."""

    alias_of: dict
    alias_from: ca.SX
    alias_to: ca.SX
    known: ca.SX
    rows: list  # remaining residuals (SX scalars), aliases substituted
    labels: list
    owners: list
    flat: ca.Function = None


def flat_function(V, rows, outputs):
    """``[V] -> [rows, outputs]`` (free symbols allowed: the parameters, time), or None if
    ``V`` is not an input CasADi takes (a symbol twice).  Its graph is sorted once for two
    substitutions of the variables: the aliases' into the rows (this pass) and the
    resolved variables' into the outputs (assemble), which share almost every node (at 848
    vehicles 887,045 instructions for the rows, 908,268 with the outputs).  A call of it
    is what ``casadi.substitute`` does after sorting (each node replayed on its operands'
    new values, an unchanged one kept): the same nodes as a substitute of either alone."""
    try:
        return ca.Function("flat", [V], [rows, outputs], {"allow_free": True, "max_io": 0})
    except RuntimeError:
        return None


def eliminate_aliases(flat, var):
    """Merge the alias equations of ``flat.eqs``; see the module docstring."""
    nS, nA = var.nS, var.nA
    uf = SignedUnionFind(var.n)
    rest = []
    for r, label, own in flat.eqs:
        pair = None
        op = r.op()
        if op == ca.OP_SUB or op == ca.OP_ADD:
            a, b = var.of(r.dep(0)), var.of(r.dep(1))
            # derivatives take part only through explicit definitions
            if a is not None and b is not None and a < nS + nA and b < nS + nA:
                pair = (a, b, 1.0 if op == ca.OP_SUB else -1.0)
        if pair is None:
            rest.append((r, label, own))
            continue
        a, b, sign = pair
        if a == b:
            raise StructureError(f"equation {label} relates '{var.names[a]}' to itself")
        if not uf.union(a, b, sign):
            raise StructureError(
                f"redundant equation {label}: '{var.names[a]}' and '{var.names[b]}' are "
                "already tied by other equations (a flange connected twice, or a closed loop "
                "of rigid connections)"
            )
    classes = defaultdict(list)
    for i in range(nS + nA):
        classes[uf.find(i)[0]].append(i)
    subs_from, subs_rep, subs_sign = [], [], []
    alias_of = {}  # eliminated index -> (representative index, sign)
    for members in classes.values():
        if len(members) == 1:
            continue
        st = [i for i in members if i < nS]
        if len(st) > 1:
            owners = [flat.states[i][1].owner.path for i in st]
            raise StructureError(
                "index 2: the inertias " + " and ".join(f"'{o}'" for o in owners)
                + " are connected rigidly (their velocities "
                + ", ".join(f"'{var.names[i]}'" for i in st)
                + " are forced equal); put a compliant element (spring, coupling) between them"
            )
        rep = st[0] if st else members[0]
        _, srep = uf.find(rep)
        for i in members:
            if i == rep:
                continue
            _, si = uf.find(i)
            sign = si * srep  # i = si*root, rep = srep*root => i = si*srep*rep
            alias_of[i] = (rep, sign)
            subs_from.append(i)
            subs_rep.append(rep)
            subs_sign.append(sign)
    # the symbols picked out of the variables' column (not a vertcat of 9,322 SX objects)
    V = var.vector
    alias_from = V[subs_from] if subs_from else ca.SX(0, 1)
    alias_to = V[subs_rep] * ca.DM(subs_sign) if subs_from else ca.SX(0, 1)
    known = ca.substitute(V, alias_from, alias_to) if subs_from else V
    R = ca.vertcat(*[r for r, _, _ in rest]) if rest else ca.SX(0, 1)
    out = ca.vertcat(*[e for _, e, _, _ in flat.outputs]) if flat.outputs else ca.SX(0, 1)
    f = flat_function(V, R, out)
    if subs_from:
        R = (f.call([known], True, False)[0] if f is not None
             else ca.substitute(R, alias_from, alias_to))
    return Aliases(alias_of, alias_from, alias_to, known,
                   ca.vertsplit(R) if R.numel() else [],
                   [lab for _, lab, _ in rest], [own for _, _, own in rest], f)
