"""Pass 7, assemble: the flat DAE ``x' = ode``, ``0 = alg`` in x, z, p, t, every named
quantity as an observable, the check that no undeclared symbol is left, the states'
order (ltdmodel.compiler.ordering: the Newton matrix's sparse LU fills less), and the
:class:`~ltdmodel.compiler.model.Model` (which runs the group-by-type pass on first use).
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ltdmodel.compiler.grouping import group_by_type
from ltdmodel.compiler.ordering import state_order
from ltdmodel.errors import ModelError, StructureError
from ltdmodel.modelling.component import time


@dataclass
class VarInfo:
    name: str
    unit: str
    description: str
    kind: str  # 'state', 'algebraic', 'derivative', 'output', 'parameter'


def grouped_builder(flat, var, al, dfn, st, order):
    """A function that runs the group-by-type pass (ltdmodel.compiler.grouping) on these
    results, the states in ``order`` (flat state indices by position in x)."""
    nS, nA, nU = var.nS, var.nA, len(st.unknown)
    params = flat.params

    def grouped():
        slot = {int(i): k for k, i in enumerate(order)}
        slot.update({i: nS + j for j, i in enumerate(st.unknown)})
        for k, (_, p) in enumerate(params):
            slot[("h", p.symbol.element_hash())] = nS + nU + k
        slot[("h", time.element_hash())] = nS + nU + len(params)
        return group_by_type(
            syms=var.syms, index=var.index, slot=slot,
            defs={i: e for i, (e, _) in dfn.defs.items()}, def_reads=dfn.reads,
            def_owner={i: al.owners[k] for i, (_, k) in dfn.defs.items()},
            rows=[al.rows[k] for k in st.keep], row_owner=[al.owners[k] for k in st.keep],
            ode_vars=[nS + nA + int(i) for i in order], owner_type=flat.owner_type,
            n_fixed=nS + nU + len(params) + 1, nx=nS, nz=nU, np_=len(params))

    return grouped


def _declared(root, x, rest, equations, outputs):
    """The Function ``[x, rest] -> [ode, alg, outputs]`` (``equations``: ode then alg), one
    sort of every graph when each symbol is declared (``x`` the states, ``rest`` the other
    known symbols); the pattern of its d ode / d x then needs no second sort.  A
    StructureError names the first symbol of the equations (then of the outputs) that is
    not known; None if the known symbols are not inputs CasADi takes (a symbol twice:
    then they are searched by symbol and found declared)."""
    ode, alg = equations
    try:
        f = ca.Function("declared", [x, rest], [ode, alg, outputs], {"allow_free": True})
        if not f.has_free():
            return f
    except RuntimeError:  # not an input CasADi takes
        f = None
    known_ids = {s.element_hash() for s in ca.vertsplit(ca.vertcat(x, rest))}
    for what, expr in (("equations", ca.vertcat(ode, alg)), ("outputs", outputs)):
        for s in ca.symvar(expr):
            if s.element_hash() not in known_ids:
                raise StructureError(
                    f"the {what} use '{s.name()}', which is not declared by any component "
                    f"of '{root.name}' (a parameter or variable of a component that was not "
                    "added to the model?)"
                )
    return f


def assemble(flat, var, al, dfn, st):
    """The :class:`~ltdmodel.compiler.model.Model` of the passes' results."""
    from ltdmodel.compiler.model import Model

    root, params, states, algs, outputs = flat.root, flat.params, flat.states, flat.algs, \
        flat.outputs
    nS, nA = var.nS, var.nA
    allnames = var.names
    resolved = dfn.resolved
    V = var.vector
    RES = al.known  # aliases -> +-representative
    if resolved:
        RES = ca.substitute(RES, dfn.Z, dfn.E)
    x = V[:nS]
    ode = RES[nS + nA:]
    z_idx = st.unknown
    z = st.U
    G = st.G
    # the names of O's rows: the variables and their derivatives, then the outputs
    named = dict.fromkeys(allnames)
    obs_names = list(named)
    for n, _, _, _ in outputs:
        if n in named:
            raise ModelError(f"duplicate name '{n}' (an output)")
        obs_names.append(n)
    # outputs may refer to any variable: express them in x, z, p, t only
    # one call of the flat Function, whose graph the aliases pass sorted (the same nodes
    # as a substitute of the outputs: ltdmodel.compiler.aliases.flat_function)
    if al.flat is not None:
        out = al.flat.call([RES], True, False)[1]
    else:
        out = ca.substitute(ca.vertcat(*[e for _, e, _, _ in outputs]) if outputs
                            else ca.SX(0, 1), V, RES)
    O = ca.vertcat(RES[:nS + nA], ode, out)
    psyms = ca.vertcat(*[q.symbol for _, q in params]) if params else ca.SX(0, 1)
    declared = _declared(root, x, ca.vertcat(z, psyms, time), (ode, G), O)
    info = {}
    for n, v in states + algs:
        info[n] = VarInfo(n, v.unit, v.description, v.kind)
    for n, v in states:
        info[f"der({n})"] = VarInfo(f"der({n})", f"({v.unit})/s", f"rate of {n}", "derivative")
    for n, _, unit, desc in outputs:
        info[n] = VarInfo(n, unit, desc, "output")
    # the states in the order of the Newton matrix's sparse LU (ltdmodel.compiler.ordering)
    order = state_order(ode, x, declared.jac_sparsity(0, 0) if declared else None)
    x, ode, states = x[order.tolist()], ode[order.tolist()], [states[i] for i in order]

    return Model(
        name=root.name,
        grouped=grouped_builder(flat, var, al, dfn, st, order),
        x=x, z=z, p=psyms,
        t=time, ode=ode, alg=G,
        state_names=[n for n, _ in states],
        state_start=np.array([v.start for _, v in states]),
        state_nominal=np.array([v.nominal for _, v in states]),
        alg_names=[allnames[i] for i in z_idx],
        alg_start=np.array([(algs[i - nS][1].start if i < nS + nA else 0.0) for i in z_idx]),
        alg_labels=st.labels,
        parameters=[p for _, p in params],
        parameter_names=[n for n, _ in params],
        observable_names=obs_names,
        observables=O,
        info=info,
        n_equations_flat=len(flat.eqs),
        constraints=flat.constraints,
    )
