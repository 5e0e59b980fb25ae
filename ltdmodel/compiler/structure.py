"""Pass 5, structure check: the equations left after aliases and definitions must match
the unknowns left one to one (scipy's maximum bipartite matching on the sparsity of
their Jacobian), otherwise the unmatched equations or unknowns are named; an equation
with no unknown left constrains states only (index 2).  The equations are then permuted
so that each matched unknown sits on the diagonal.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from ltdmodel.errors import StructureError


@dataclass
class Structure:
    """``unknown``: variable indices of the algebraic unknowns z, in order; ``U`` their
    symbols; ``G``, ``labels``, ``keep``: the implicit equations (their residuals, labels
    and rows among the remaining equations), permuted onto the diagonal."""

    unknown: list
    U: ca.SX
    G: ca.SX
    labels: list
    keep: list


def check_structure(var, al, dfn):
    """Match the implicit equations ``dfn.G`` with the unknowns; raise a StructureError
    naming what does not match."""
    G, glabels, keep = dfn.G, dfn.labels, dfn.keep
    allnames, index = var.names, var.index
    unknown = [i for i in range(var.nS, var.n) if i not in al.alias_of and i not in dfn.resolved]
    U = var.vector[unknown] if unknown else ca.SX(0, 1)
    nG, nU = G.numel(), len(unknown)
    J = ca.jacobian(G, U).sparsity() if (nG and nU) else None
    rows, cols = J.get_triplet() if J is not None else ([], [])
    mat = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(nG, nU))
    match = (maximum_bipartite_matching(mat, perm_type="column") if nG and nU
             else -np.ones(nG, dtype=int))
    unmatched_rows = [k for k in range(nG) if match[k] < 0]
    matched_cols = {int(c) for c in match if c >= 0}
    unmatched_cols = [unknown[j] for j in range(nU) if j not in matched_cols]
    no_unknown = [k for k in range(nG) if mat.indptr[k + 1] == mat.indptr[k]]
    if unmatched_rows or unmatched_cols:
        free = ""
        if unmatched_cols:
            free = ", while nothing determines " + ", ".join(
                f"'{allnames[i]}'" for i in unmatched_cols[:10])
        if no_unknown:
            k = no_unknown[0]
            inv = [allnames[index[s.element_hash()]] for s in ca.symvar(G[k])
                   if s.element_hash() in index]
            if not inv:
                raise StructureError(
                    f"equation {glabels[k]} involves no unknown: it is redundant or "
                    "contradicts the others"
                )
            owners = sorted({n.rsplit(".", 1)[0] for n in inv})
            raise StructureError(
                f"index 2: equation {glabels[k]} constrains the states {inv} of "
                f"{owners} with no free unknown left{free}; connect them through a "
                "compliant element instead of rigidly, or determine the free variable"
            )
        parts = [f"{nG} equations for {nU} unknowns after eliminating aliases"]
        if unmatched_cols:
            parts.append("under-determined: nothing determines "
                         + ", ".join(f"'{allnames[i]}'" for i in unmatched_cols[:10]))
        if unmatched_rows:
            parts.append("over-determined or singular: no unknown left for "
                         + "; ".join(glabels[k] for k in unmatched_rows[:10]))
        raise StructureError("; ".join(parts))
    if nG:
        # equations permuted so that each matched unknown sits on the diagonal
        perm = np.empty(nU, dtype=int)
        perm[match] = np.arange(nG)
        G = ca.vertcat(*[G[int(k)] for k in perm])
        glabels = [glabels[int(k)] for k in perm]
        keep = [keep[int(k)] for k in perm]
    return Structure(unknown, U, G, glabels, keep)
