"""Group-by-type pass: the compiled DAE as one small template per component structure,
evaluated with ``Function.map`` over its instances.

After aliases and explicit definitions have been found (ltdmodel.compiler), every
remaining quantity of the DAE is one of

* a *definition* ``w = expr`` (expr in states, algebraic unknowns, parameters, ``t`` and
  other definitions), owned by the component whose equation it came from;
* an *implicit row* ``0 = r`` of the algebraic part, owned the same way.

The flat model substitutes every definition into its users, which makes one graph of the
whole train.  Here each component instance becomes a *unit*: its definitions resolved
among themselves only, as a function of the symbols it reads (its inputs: states,
unknowns, parameters, ``t`` and the definitions of other units).  Units that read each
other's definitions in a cycle are merged.  A unit's *level* is one more than the
highest level of the units it reads, and within a level, units whose functions are the
same up to the names of their inputs and the values of their numeric constants share one
template (compared by CasADi's print of their algorithm, constants left out: see
:class:`_Structures`); the constants that differ between its instances become inputs.

Evaluation keeps one work vector ``W = [x; z; p; t; outputs of level 1; ...]``: each
group gathers its inputs from ``W`` with one index matrix (columns: instances), calls
``template.map(n, "serial")`` and appends its outputs.  ``ode`` and ``alg`` are picked
from ``W`` at the end.  The operations are those of the flat model, evaluated in the
same order per element, so the two residuals agree to rounding (tests/compiler/test_grouped.py).
"""

import re
from collections import defaultdict
from dataclasses import dataclass, replace
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ltdmodel.compiler.definitions import substitution_passes


@dataclass
class Group:
    """One template and the instances it is mapped over."""

    name: str  # e.g. "Coupling_2"
    template: ca.Function  # (n_in,) -> (n_out,)
    owners: list  # the instance names (component paths), one per column
    gather: np.ndarray  # (n_in, n_inst) indices into W
    base: int  # W index of the first output (outputs: n_out x n_inst, column-major)
    level: int

    def _derivative(self, var):
        """(input, outputs, d outputs / d input[var]) of the template as SX, built once
        per ``var``."""
        cache = self.__dict__.setdefault("_der", {})
        if var not in cache:
            x = self.template.sx_in(0)
            out = self.template.call([x])[0]
            cache[var] = (x, out, ca.jacobian(out, x[list(var)]))
        return cache[var]

    def jacobian_template(self, var):
        """``(J, sparsity)``: the Function of the template's input giving the nonzeros of
        ``d out / d in[var]`` (column-major), and their sparsity (built once per ``var``,
        the positions of the inputs that depend on the unknowns)."""
        cache = self.__dict__.setdefault("_jac", {})
        if var not in cache:
            x, _, jt = self._derivative(var)
            cache[var] = (ca.Function(f"j{self.template.name()}", [x],
                                      [jt.get_nz(False, slice(None))], ["in"], ["jac"]),
                          jt.sparsity())
        return cache[var]

    def value_and_jacobian(self, var):
        """The Function of the template's input giving its outputs followed by the
        nonzeros of :meth:`jacobian_template` (one expression graph, built once)."""
        cache = self.__dict__.setdefault("_valjac", {})
        if var not in cache:
            x, out, jt = self._derivative(var)
            cache[var] = ca.Function(f"vj{self.template.name()}", [x], [ca.vertcat(
                out, ca.vec(jt.get_nz(False, slice(None))))], ["in"], ["out"])
        return cache[var]

    @property
    def n_in(self):
        return self.gather.shape[0]

    @property
    def n_out(self):
        return self.template.size1_out(0)

    @property
    def n(self):
        return len(self.owners)


class GroupedDAE:
    """The DAE ``x' = ode(x, z, p, t)``, ``0 = alg(x, z, p, t)`` as mapped templates."""

    def __init__(self, nx, nz, np_, groups, levels, ode_index, alg_index, n_work, constants):
        self.nx, self.nz, self.np = nx, nz, np_
        self.groups = groups
        self.levels = levels  # list of lists of group positions
        self.ode_index = np.asarray(ode_index, dtype=int)
        self.alg_index = np.asarray(alg_index, dtype=int)
        self.n_work = n_work
        self.constants = constants  # the lifted per-instance constants (W after t)

    def __repr__(self):
        return (f"GroupedDAE({len(self.groups)} templates over "
                f"{sum(g.n for g in self.groups)} instances, {len(self.levels)} levels)")

    def summary(self):
        """Rows (template, instances, inputs, outputs, SX instructions, level)."""
        return [(g.name, g.n, g.n_in, g.n_out, g.template.n_instructions(), g.level)
                for g in self.groups]

    def jacobian_program(self, x_scale, row_scale):
        """The chain rule of :meth:`expressions` as index arrays (:class:`JacobianProgram`):
        the Jacobian ``J = diag(row_scale) d[ode; alg] / d[xs; z]`` (``x = x_scale * xs``)
        from the values of the templates' Jacobians, with no sparse matrix algebra at run
        time.  The structure is built once; a scaling only fills ``start`` and ``scale``."""
        if "_program" not in self.__dict__:
            self._program = _jacobian_program(self)
        s = self._program
        return replace(
            s, start=np.concatenate([np.asarray(x_scale, dtype=float), np.ones(self.nz)]),
            scale=[np.asarray(row_scale, dtype=float)[r] for r in s.row])

    def expressions(self, x, z, p, t, jacobian=False, x_scale=None, kernel=None, chain=None):
        """``(ode, alg)`` as MX expressions of the MX vectors x, z, p and scalar t; with
        ``jacobian``, also ``J = d[ode; alg] / d[xs; z]`` where ``x = x_scale * xs``
        (``x_scale``: a vector, default ones).

        The Jacobian follows the grouped structure (the chain rule over the levels): each
        group's outputs have the derivative ``J_template(in) . d(in)/d(xs, z)``, with
        ``J_template`` the template's own sparse Jacobian mapped over the instances (one
        block-diagonal matrix per group) and ``d(in)/d(xs, z)`` the rows of the work
        vector's derivative at the gathered inputs.

        ``kernel(group, kind, f)`` (``kind``: "res", "jac" or "valjac"), if given, may return a
        Function evaluating ``f`` over the group's instances in the transposed layout
        (input ``n x n_in``, output ``n x n_out``: one column per input, contiguous over
        the instances, as :mod:`ltdmodel.codegen.kernels` writes them) to use instead of
        ``f.map(n, "serial")``; None keeps the map.

        ``chain(values)``, if given (with ``jacobian``), replaces the sparse products:
        ``values`` is the column of every group's template-Jacobian values (in the order
        of :meth:`jacobian_program`, whose ``var`` are the inputs differentiated) and
        ``chain`` returns what the call returns in place of ``J``."""
        W = ca.vertcat(x, z, p, t, ca.DM(self.constants))
        nxz = self.nx + self.nz
        if jacobian:
            sc = np.ones(self.nx) if x_scale is None else np.asarray(x_scale, dtype=float)
            D = ca.MX(ca.vertcat(ca.DM(ca.Sparsity.diag(nxz), np.concatenate(
                [sc, np.ones(self.nz)])), ca.DM(W.numel() - nxz, nxz)))
            var_of = self.jacobian_program(sc, np.ones(nxz)).var if chain else None
            values = []

        def mapped(g, f, kind):
            """f over the group's instances, as one column (instance after instance)."""
            k = kernel(g, kind, f) if kernel and g.n_in else None
            if k is not None:
                # a kernel may run over more lanes than instances (padded with copies of
                # the last one): only the first n outputs are kept
                n_k = k.size1_in(0)
                gather = np.hstack([g.gather, np.repeat(g.gather[:, -1:], n_k - g.n, axis=1)])
                out = k(ca.reshape(W[gather.ravel(order="C").tolist()], n_k, g.n_in))
                return ca.reshape((out[:g.n, :] if n_k > g.n else out).T, -1, 1)
            inp = (ca.reshape(W[g.gather.ravel(order="F").tolist()], g.n_in, g.n)
                   if g.n_in else ca.MX(0, g.n))
            return ca.reshape((f if g.n == 1 else f.map(g.n, "serial"))(inp), -1, 1)

        for level in self.levels:
            parts, dparts = [], []
            for gi in level:
                g = self.groups[gi]
                var = var_of[gi] if chain else None
                if var:
                    # outputs and Jacobian values from one function: the Jacobian repeats
                    # the outputs' operations, so the outputs come (almost) for free
                    both = ca.reshape(mapped(g, g.value_and_jacobian(var), "valjac"),
                                      g.n_out + g.jacobian_template(var)[1].nnz(), g.n)
                    parts.append(ca.reshape(both[:g.n_out, :], -1, 1))
                    values.append(ca.reshape(both[g.n_out:, :], -1, 1))
                    continue
                parts.append(mapped(g, g.template, "res"))
                if jacobian and not chain:
                    # only the inputs that depend on (xs, z) in some instance: parameters,
                    # t and lifted constants have no derivative to carry
                    live = set(D.sparsity().row())
                    var = tuple(r for r in range(g.n_in)
                                if any(int(k) in live for k in g.gather[r]))
                    if not var:
                        dparts.append(ca.MX(g.n_out * g.n, nxz))
                        continue
                    jf, sp = g.jacobian_template(var)
                    block = ca.MX(ca.diagcat(*[sp] * g.n), mapped(g, jf, "jac"))
                    vidx = g.gather[list(var), :].ravel(order="F").tolist()
                    dparts.append(ca.mtimes(block, D[vidx, :]))
            W = ca.vertcat(W, *parts)
            if jacobian and not chain:
                D = ca.vertcat(D, *dparts)
        ode = W[self.ode_index.tolist()] if self.nx else ca.MX(0, 1)
        alg = W[self.alg_index.tolist()] if self.nz else ca.MX(0, 1)
        if not jacobian:
            return ode, alg
        if chain:
            return ode, alg, chain(ca.vertcat(*values) if values else ca.MX(0, 1))
        rows = self.ode_index.tolist() + self.alg_index.tolist()
        return ode, alg, D[rows, :]

    def function(self, name="grouped"):
        """``F(x, z, p, t) -> (ode, alg)`` (unscaled states), an MX Function."""
        x, z = ca.MX.sym("x", self.nx), ca.MX.sym("z", self.nz)
        p, t = ca.MX.sym("p", self.np), ca.MX.sym("t")
        ode, alg = self.expressions(x, z, p, t)
        return ca.Function(name, [x, z, p, t], [ode, alg], ["x", "z", "p", "t"],
                           ["ode", "alg"])


@dataclass
class JacobianProgram:
    """``J`` from the templates' Jacobian values ``A`` (every group with a derivative, in
    group order, instance after instance, each instance's values in the order of its
    template Jacobian's nonzeros) through one buffer ``B``:

    * ``B[:n0] = start`` (the derivatives of the states and unknowns: ``x_scale``, ones);
    * ``B[n0 + t] = sum(A[ia[j]] * B[ib[j]] for j in range(ptr[t], ptr[t+1]))``: the
      nonzeros of each group output's derivative row, level after level;
    * block ``k`` of ``J`` (ode/x, alg/x, ode/z, alg/z) has the nonzeros
      ``B[take[k]] * scale[k]``, in the order of ``sparsity[k]`` (``scale[k]``: the row
      scale of each nonzero's row ``row[k]`` of ``[ode; alg]``)."""

    var: dict  # group index -> template inputs differentiated (empty: none)
    ptr: np.ndarray
    ia: np.ndarray
    ib: np.ndarray
    sparsity: list
    take: list
    row: list
    start: np.ndarray = None
    scale: list = None
    #: the end of each level's rows of ``B`` (after ``start``): a level's rows read only
    #: rows of the levels before it (so its rows can run in parallel)
    level_rows: list = None

    @property
    def n_values(self):
        return int(self.ia.max()) + 1 if self.ia.size else 0

    @property
    def n_buffer(self):
        return self.start.size + self.ptr.size - 1


def _jacobian_program(dae):
    """The scaling-free structure of :class:`JacobianProgram` (``start`` and ``scale``
    are filled by :meth:`GroupedDAE.jacobian_program`)."""


    nx, nz = dae.nx, dae.nz
    nxz = nx + nz
    rows = {w: ((w, w),) for w in range(nxz)}  # W position -> ((column, B index), ...)
    ptr, ia, ib = [0], [], []
    nbuf, offset, var_of = nxz, 0, {}
    level_rows = []
    for level in dae.levels:
        new = {}
        for gi in level:
            g = dae.groups[gi]
            var = tuple(r for r in range(g.n_in) if any(int(k) in rows for k in g.gather[r]))
            var_of[gi] = var
            if not var:
                continue
            _, sp = g.jacobian_template(var)
            nz_rows, nz_cols = sp.row(), sp.get_col()
            nnz = sp.nnz()
            for c in range(g.n):
                acc = defaultdict(list)  # (output, column) -> [(A index, B index)]
                for k in range(nnz):
                    src = int(g.gather[var[nz_cols[k]], c])
                    for col, b in rows.get(src, ()):
                        acc[(nz_rows[k], col)].append((offset + c * nnz + k, b))
                per_out = defaultdict(list)
                for (r, col), terms in sorted(acc.items()):
                    ia.extend(a for a, _ in terms)
                    ib.extend(b for _, b in terms)
                    ptr.append(len(ia))
                    per_out[r].append((col, nbuf))
                    nbuf += 1
                for r, entries in per_out.items():
                    new[g.base + c * g.n_out + r] = tuple(entries)
            offset += nnz * g.n
        rows.update(new)
        level_rows.append(len(ptr) - 1)
    final = list(dae.ode_index) + list(dae.alg_index)
    blocks = {k: ([], [], [], []) for k in range(4)}  # rows, cols, B index, final row
    for i, w in enumerate(final):
        for col, b in rows.get(int(w), ()):
            k = (0 if i < nx else 1) + (0 if col < nx else 2)
            rr, cc, bb, ss = blocks[k]
            rr.append(i if i < nx else i - nx)
            cc.append(col if col < nx else col - nx)
            bb.append(b)
            ss.append(i)
    shapes = [(nx, nx), (nz, nx), (nx, nz), (nz, nz)]
    sparsity, take, row = [], [], []
    for k in range(4):
        rr, cc, bb, ss = (np.array(v) for v in blocks[k])
        order = np.lexsort((rr, cc)) if rr.size else np.array([], dtype=int)  # column-major
        sp = ca.Sparsity.triplet(*shapes[k], rr[order].tolist(), cc[order].tolist())
        sparsity.append(sp)
        take.append(bb[order].astype(int) if rr.size else np.array([], dtype=int))
        row.append(ss[order].astype(int) if rr.size else np.array([], dtype=int))
    return JacobianProgram(var_of, np.array(ptr), np.array(ia, dtype=int),
                           np.array(ib, dtype=int), sparsity, take, row,
                           level_rows=level_rows)


def _signature(f):
    """The instruction list of the SX Function ``f`` with its numeric constants left out
    (the structure: operations and their wiring), the constants' values, and whether it
    calls other functions (whose identity the list does not hold)."""
    n = f.n_instructions()
    ids = [f.instruction_id(k) for k in range(n)]
    sig = tuple((o, tuple(f.instruction_input(k)), tuple(f.instruction_output(k)))
                for k, o in enumerate(ids))
    consts = [f.instruction_constant(k) for k, o in enumerate(ids) if o == ca.OP_CONST]
    return (f.size1_in(0), f.size1_out(0), sig), consts, ca.OP_CALL in ids


#: a constant's line in CasADi's print of an SX algorithm ("@3 = -1.5;"): a number only
_CONST_LINE = re.compile(r" = [^@\[\](){};\n]+;$", re.M)


#: a number's line, as CasADi prints a constant ("@3 = -1.5;", "@4 = 1e-06;", "@5 = inf;")
_NUMBER_LINE = re.compile(r" = -?(?:\d+(?:\.\d*)?(?:e[-+]\d+)?|inf|nan);$", re.M)
#: the other lines of a name only: a free variable's ("@6 = veh1.v;")
_NAME_LINE = re.compile(r" = (?!C;)[^@\[\](){};\n]+;$", re.M)


def _body(f):
    """The algorithm of the SX Function ``f`` as CasADi prints it (one line per
    instruction: operation, work registers, input and output positions; made in one call
    in C++); None if it is not one line per instruction."""
    body = f.str(True).partition("\nAlgorithm:\n")[2]
    return body if body.count("\n") + 1 == f.n_instructions() else None


def _printed(f):
    """:func:`_body` with the constants' values replaced by ``C``."""
    body = _body(f)
    return None if body is None else _CONST_LINE.sub(" = C;", body)


def _printed_free(h, n_free):
    """:func:`_body` of ``h``, whose inputs are its ``n_free`` free variables, with the
    constants' values replaced by ``C`` and the variables' names by ``P`` (the k-th such
    line is the k-th variable of ``h.free_sx()``: the print of ``h`` with them as its
    input vector has ``input[0][k]`` there); None unless every variable was found by its
    name (a name that reads as a number, or has brackets)."""
    body = _body(h)
    if body is None:
        return None
    text, n = _NAME_LINE.subn(" = P;", _NUMBER_LINE.sub(" = C;", body))
    return text if n == n_free else None


def _as_inputs(text):
    """:func:`_printed_free`'s text as :func:`_printed` prints the same function with its
    free variables as the input vector."""
    k = iter(range(text.count(" = P;")))
    return re.sub(r" = P;$", lambda m: f" = input[0][{next(k)}];", text, flags=re.M)


@lru_cache(maxsize=1)
def _unambiguous_ops():
    """The operations whose printed line names them: every operation CasADi makes from
    one or two operands (symbols or a constant), with the form of each line it prints
    (registers and positions left out); an operation is unambiguous if no other one
    printed the same form (``pow`` is both OP_POW and OP_CONSTPOW)."""
    x, y, c = ca.SX.sym("x"), ca.SX.sym("y"), ca.SX(2.5)
    made = []
    ops = {getattr(ca, n) for n in dir(ca) if n.startswith("OP_")}
    for op in sorted(o for o in ops if isinstance(o, int)):
        for args in ((x,), (x, y), (x, c), (c, x)):
            try:
                made.append(ca.SX.unary(op, x) if len(args) == 1 else ca.SX.binary(op, *args))
            except (RuntimeError, NotImplementedError, TypeError):
                continue
    f = ca.Function("f", [ca.vertcat(x, y)], made)  # one print for them all
    forms = defaultdict(set)
    lines = f.str(True).partition("\nAlgorithm:\n")[2].split("\n")
    for k, line in enumerate(lines[:f.n_instructions()]):
        form = re.sub(r"@\d+|\[\d+\]", "@", _CONST_LINE.sub(" = C;", line))
        forms[form].add(f.instruction_id(k))
    ops = set().union(*forms.values())
    return frozenset(o for o in ops if all(len(s) == 1 for s in forms.values() if o in s))


class _Structures:
    """The key of a unit's template, ``(level, number)``: one number per signature
    (:func:`_signature`: units equal up to their constants share it), or, for units that
    call other functions, per serialisation of the unit on canonical input symbols (a
    call's instruction does not name the function called: such units share a template
    only when identical).

    The signature is read once per printed algorithm (:func:`_printed_free`: constants
    and names left out); a unit printed as one read before has that signature, once the
    operations whose print is not theirs alone (:func:`_unambiguous_ops`) are checked,
    and its own constants (read at the constant instructions).  Read for every unit, the
    instruction list (three SWIG calls an instruction) cost about 1 ms per brake
    cylinder, and the canonical serialisation that found units equal about 0.6 ms; the
    print costs about 1 us per instruction."""

    def __init__(self):
        self.printed = {}  # (level, n_in, n_out, print) -> (key, constants' k, checks)
        self.serialised = {}  # (level, canonical serialisation) -> (key, _signature)
        self.numbers = {}  # (level, signature) -> key
        self.canon = ca.SX.sym("c", 64)

    def _number(self, level, structure):
        return self.numbers.setdefault((level, structure), (level, len(self.numbers)))

    def key(self, level, h, inputs, out):
        """``(key, constants, calls, f)`` of a unit: ``h`` the function of its outputs
        ``out`` with its inputs as free variables (``inputs``, ``h.free_sx()``); ``f`` is
        its function of the input vector, built for the first unit of each structure (the
        template's: a structure's key is made only here), else None."""
        text = _printed_free(h, len(inputs))
        known = self.printed.get((level, len(inputs), h.size1_out(0), text))
        if known is not None and all(h.instruction_id(k) == op for k, op in known[2]):
            key, const_k, _ = known
            return key, [h.instruction_constant(k) for k in const_k], False, None
        f = ca.Function("u", [ca.vertcat(*inputs) if inputs else ca.SX(0, 1)], [out])
        sig, consts, calls = _signature(f)
        if calls:
            return (*self._serialised(level, f), f)
        key = self._number(level, sig)
        if text is not None and known is None and _as_inputs(text) == _printed(f):
            ops = [o for o, _, _ in sig[2]]
            const_k = [k for k, o in enumerate(ops) if o == ca.OP_CONST]
            if const_k == [k for k, line in enumerate(text.split("\n"))
                           if line.endswith(" = C;")]:
                sure = _unambiguous_ops()
                checks = [(k, o) for k, o in enumerate(ops) if o not in sure]
                self.printed[(level, len(inputs), h.size1_out(0), text)] = (
                    key, const_k, checks)
        return key, consts, False, f

    def _serialised(self, level, f):
        """Units with calls: keyed by their serialisation on canonical inputs."""
        n_in = f.size1_in(0)
        if n_in > self.canon.numel():
            self.canon = ca.SX.sym("c", 2 * n_in)
        c = self.canon[:n_in]
        skey = (level, ca.Function("u", [c], [f(c)]).serialize())
        if skey not in self.serialised:
            self.serialised[skey] = (self._number(level, skey), _signature(f))
        key, (_, consts, calls) = self.serialised[skey]
        return key, consts, calls


def _rebuild(f, lift):
    """``f`` (one vector input, one vector output, no calls) with the constants at the
    positions ``lift`` (in the order of its constant instructions) turned into extra
    inputs; returns (input vector, output vector).  The operations are replayed in the
    same order, so the values are the same."""
    x = ca.SX.sym("in", f.size1_in(0))
    c = ca.SX.sym("k", len(lift))
    slot = {j: c[m] for m, j in enumerate(lift)}
    work = {}
    out = [ca.SX(0)] * f.size1_out(0)
    nconst = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[o[0]] = x[i[1]]
        elif op == ca.OP_OUTPUT:
            out[o[1]] = work[i[0]]
        elif op == ca.OP_CONST:
            work[o[0]] = slot.get(nconst, ca.SX(f.instruction_constant(k)))
            nconst += 1
        elif len(i) == 1:
            work[o[0]] = ca.SX.unary(op, work[i[0]])
        else:
            work[o[0]] = ca.SX.binary(op, work[i[0]], work[i[1]])
    return ca.vertcat(x, c), ca.vertcat(*out)


def _instruction_dag(f):
    """The instructions of ``f`` (one vector input, one vector output, no calls) as a
    graph: per instruction ``(op, the instructions whose values it reads, the input's
    element or the constant's value)`` (None for an output), and per output element the
    instruction whose value it takes."""
    work, nodes, outs = {}, [], [None] * f.size1_out(0)
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outs[o[1]] = work[i[0]]
            nodes.append(None)
            continue
        if op == ca.OP_INPUT:
            nodes.append((op, (), i[1]))
        elif op == ca.OP_CONST:
            nodes.append((op, (), f.instruction_constant(k)))
        else:
            nodes.append((op, tuple(work[r] for r in i), None))
        work[o[0]] = k
    return nodes, outs


def _same_arithmetic(a, b):
    """Whether the unit of graph ``b`` (:func:`_instruction_dag`) computes the operations
    of the template of graph ``a`` on its own inputs and constants: both graphs read from
    their outputs down are the same expression, operation for operation (operands in
    order), leaves aside; then ``(inputs, constants)``: per input element of ``a`` the
    element of ``b`` read there, per constant instruction of ``a`` the value ``b`` has
    there (consistent: ``a``'s input or constant read in two places is ``b``'s same one
    there; ``b`` may read one constant node where ``a`` has two, as CasADi keeps equal
    constants as one node, but not one input where ``a`` reads two: the template's
    Jacobian would add the two derivatives in another order than ``b``'s own).  None if
    not."""
    (na, oa), (nb, ob) = a, b
    if len(oa) != len(ob):
        return None
    inputs, consts, seen = {}, {}, set()
    todo = list(zip(oa, ob))
    while todo:
        pair = todo.pop()
        if pair in seen:
            continue
        seen.add(pair)
        x, y = na[pair[0]], nb[pair[1]]
        if x[0] != y[0] or len(x[1]) != len(y[1]):
            return None
        if x[0] == ca.OP_INPUT:
            if inputs.setdefault(x[2], y[2]) != y[2]:
                return None
        elif x[0] == ca.OP_CONST:
            if consts.setdefault(pair[0], y[2]).hex() != y[2].hex():  # bit for bit
                return None
        else:
            todo.extend(zip(x[1], y[1]))
    if len(set(inputs.values())) != len(inputs):
        return None
    return inputs, consts


def _merge_singletons(pending, kinds):
    """Put each structure of one instance into a structure of more instances of the same
    level and kind whose arithmetic it has with other constant values
    (:func:`_same_arithmetic`): CasADi keeps equal constants as one node, so a brake
    cylinder whose two constants happen to be equal (equidistant from two locomotives of
    the same lag) has one constant instruction fewer than the others, and would be a
    template of its own (a kernel and a Jacobian kernel more in the C phase).  The
    template of the larger structure gives the same operations on the same values: the
    instance joins it (in unit order) with its inputs and constants in that template's
    order; its constants that differ from the others' are lifted as any others are."""
    def dag(key):
        if key not in dags:
            dags[key] = _instruction_dag(pending[key][0]["f"])
        return dags[key]

    dags = {}
    groups = sorted((k for k, inst in pending.items() if len(inst) > 1 and not inst[0]["calls"]),
                    key=lambda k: -len(pending[k]))
    for key in [k for k, inst in pending.items() if len(inst) == 1 and not inst[0]["calls"]]:
        (d,) = pending[key]
        n_out = d["f"].size1_out(0)
        for big in groups:
            f = pending[big][0]["f"]
            if (big[0] != key[0] or kinds[big] != kinds[key] or f.size1_out(0) != n_out
                    or f.n_instructions() < d["f"].n_instructions()):
                continue
            found = _same_arithmetic(dag(big), dag(key))
            if found is None:
                continue
            inputs, consts = found
            const_k = [k for k, node in enumerate(dag(big)[0])
                       if node is not None and node[0] == ca.OP_CONST]
            inst = pending[big]
            joined = dict(d, slots=[d["slots"][inputs[r]] for r in range(f.size1_in(0))],
                          consts=[consts[k] for k in const_k], f=None)
            at = next((n for n, e in enumerate(inst) if e["unit"] > d["unit"]), len(inst))
            inst.insert(at, joined)
            del pending[key]
            break


def _defs_read(index, def_unit, exprs):
    """The defined variables that the expressions ``exprs`` read."""
    if not exprs:
        return set()
    found = (index.get(s.element_hash()) for s in ca.symvar(ca.vertcat(*exprs)))
    return {j for j in found if j is not None and j in def_unit}


def _resolved_batches(units, defs, rows, syms, def_reads, read_defs):
    """The outputs of the units that read their own definitions (``units``: (dk, outs_d,
    rk, ms) each: the unit's definitions, those of them read elsewhere, its rows, its
    members): the definitions substituted into each other, in as many passes as their
    chains of reads need (``def_reads``: definition -> the definitions it reads), then
    into the rows; returns each unit's outputs (``outs_d``, then its rows).

    A unit's substitution is its own, but units that need the same number of passes and
    read none of each other's definitions are substituted in one call (a CasADi call has
    a cost of its own, whatever its size): replaying them together makes each
    unit's graph the one its own call would (a node two units shared is made once for
    both instead of once for each; a unit's template sees only its own graph)."""
    batches = {}  # passes -> [(units, their definitions, what they read)]
    for n, (dk, _, _, ms) in enumerate(units):
        own = set(dk)
        passes = substitution_passes({i: def_reads[i] & own for i in dk})
        reads = set().union(*[read_defs[u] for u in ms]) - own
        for batch in batches.setdefault(passes, []):
            if reads.isdisjoint(batch[1]) and own.isdisjoint(batch[2]):
                break
        else:
            batch = ([], set(), set())
            batches[passes].append(batch)
        batch[0].append(n)
        batch[1].update(own)
        batch[2].update(reads)
    out = [None] * len(units)
    for passes, found in batches.items():
        for members, _, _ in found:
            dk = [i for n in members for i in units[n][0]]
            rk = [r for n in members for r in units[n][2]]
            Z = ca.vertcat(*[syms[i] for i in dk])
            E = ca.vertcat(*[defs[i] for i in dk])
            for _ in range(passes):
                E = ca.substitute(E, Z, E)
            if rk:
                E = ca.vertcat(E, ca.substitute(ca.vertcat(*[rows[r] for r in rk]), Z, E))
            # each unit's outputs picked from E (its definitions read elsewhere, then its
            # rows, after all definitions): one indexing and a slice per unit, as a
            # concatenation per unit costs tens of us whatever its size
            at = {i: k for k, i in enumerate(dk)}
            pick, ends, row = [], [], len(dk)
            for n in members:
                _, outs_d, rk_n, _ = units[n]
                pick += [at[i] for i in outs_d] + list(range(row, row + len(rk_n)))
                row += len(rk_n)
                ends.append(len(pick))
            picked = E[pick]
            for n, a, b in zip(members, [0] + ends[:-1], ends):
                out[n] = picked[a:b]
    return out


def _units(*, index, defs, def_reads, def_owner, rows, row_owner, ode_vars):
    """The units (per owner, its definitions and implicit rows), merged where they read
    each other in a cycle, with their levels: ``(owners, unit_defs, unit_rows, read_defs,
    merged, level, needed)``, ``needed`` the definitions read outside their unit."""
    owners = list(dict.fromkeys([def_owner[i] for i in defs] + list(row_owner)))
    uid = {o: k for k, o in enumerate(owners)}
    unit_defs = defaultdict(list)
    for i in defs:  # dict order: the definitions' order of discovery
        unit_defs[uid[def_owner[i]]].append(i)
    unit_rows = defaultdict(list)
    for r, o in enumerate(row_owner):
        unit_rows[uid[o]].append(r)
    def_unit = {i: uid[def_owner[i]] for i in defs}

    # unit graph: A reads a definition of B
    nU = len(owners)
    read_defs = [set().union(*[def_reads[i] for i in unit_defs[u]])
                 | _defs_read(index, def_unit, [rows[r] for r in unit_rows[u]])
                 for u in range(nU)]
    reads = [{def_unit[j] for j in read_defs[u]} - {u} for u in range(nU)]
    # merge cycles (strongly connected units)
    ii = [u for u in range(nU) for _ in reads[u]]
    jj = [v for u in range(nU) for v in reads[u]]
    adj = csr_matrix((np.ones(len(ii)), (ii, jj)), shape=(nU, nU))
    ncomp, comp = connected_components(adj, directed=True, connection="strong")
    members = defaultdict(list)
    for u in range(nU):
        members[comp[u]].append(u)
    merged = [members[c] for c in sorted(members, key=lambda c: min(members[c]))]
    mid = {u: k for k, ms in enumerate(merged) for u in ms}
    mreads = [{mid[v] for u in ms for v in reads[u]} - {k} for k, ms in enumerate(merged)]

    # levels of the condensed (acyclic) graph
    level = [None] * len(merged)

    def lev(k):
        if level[k] is None:
            stack = [k]
            while stack:
                a = stack[-1]
                todo = [b for b in mreads[a] if level[b] is None]
                if todo:
                    stack.extend(todo)
                    continue
                stack.pop()
                level[a] = 1 + max((level[b] for b in mreads[a]), default=-1)
        return level[k]

    for k in range(len(merged)):
        lev(k)

    # definitions needed outside their unit: read by another unit, or a derivative
    needed = {i for i in ode_vars if i in defs}
    for u in range(nU):
        needed.update(j for j in read_defs[u] if mid[def_unit[j]] != mid[u])

    return owners, unit_defs, unit_rows, read_defs, merged, level, needed


def _layout(templates, *, slot, rows, ode_vars, n_fixed, nx, nz, np_):
    """The :class:`GroupedDAE` of ``templates`` (level, kind, function, instances, lifted
    constants): W positions of every output, each group's gather, the ode/alg indices."""
    constants = []  # the lifted constants' values: the constant block of W
    n_const = sum(len(lift) * len(inst) for _, _, _, inst, lift in templates)
    cbase = n_fixed
    pos = {}  # variable index -> W position, for defined variables
    row_pos = {}
    groups, levels = [], []
    w = n_fixed + n_const
    count = defaultdict(int)
    for L in sorted({t[0] for t in templates}):
        lv = []
        for _, kind, f, inst, lift in [t for t in templates if t[0] == L]:
            n_out = f.size1_out(0)
            n_in = f.size1_in(0)
            gather = np.empty((n_in, len(inst)), dtype=int)
            for c, d in enumerate(inst):
                for r, (kd, j) in enumerate(d["slots"]):
                    if kd == "h":
                        gather[r, c] = slot[("h", j)]
                    elif j in pos:
                        gather[r, c] = pos[j]
                    else:
                        gather[r, c] = slot[j]
                nv = len(d["slots"])
                for m, j in enumerate(lift):
                    gather[nv + m, c] = cbase + len(constants)
                    constants.append(d["consts"][j])
                for r, i in enumerate(d["outs"]):
                    pos[i] = w + c * n_out + r
                for r, row in enumerate(d["rows"]):
                    row_pos[row] = w + c * n_out + len(d["outs"]) + r
            nm = f"{kind}_{count[kind]}"
            count[kind] += 1
            template = ca.Function(f"k_{nm}", [f.sx_in(0)], [f.call([f.sx_in(0)])[0]],
                                   ["in"], ["out"])
            groups.append(Group(nm, template, [d["name"] for d in inst], gather, w, L))
            lv.append(len(groups) - 1)
            w += n_out * len(inst)
        levels.append(lv)

    def where(i):
        return pos[i] if i in pos else slot[i]

    ode_index = [where(i) for i in ode_vars]
    alg_index = [row_pos[r] for r in range(len(rows))]
    return GroupedDAE(nx, nz, np_, groups, levels, ode_index, alg_index, w,
                      np.array(constants, dtype=float))


def group_by_type(*, syms, index, slot, defs, def_reads, def_owner, rows, row_owner, ode_vars,
                  owner_type, n_fixed, nx, nz, np_):
    """Build the :class:`GroupedDAE`.

    ``syms``: every variable symbol by variable index; ``index``: element_hash -> variable
    index; ``slot``: variable index -> W position for states and unknowns, and
    element_hash -> W position for parameters and t (key ``("h", hash)``);
    ``defs``: variable index -> defining expression (aliases substituted, definitions
    not); ``def_reads``: variable index -> the definitions its expression reads;
    ``def_owner``: variable index -> owner path; ``rows``/``row_owner``: the
    implicit algebraic rows in their final order and their owners; ``ode_vars``: per state
    the variable index of its derivative; ``owner_type``: owner path -> class name.
    """
    owners, unit_defs, unit_rows, read_defs, merged, level, needed = _units(
        index=index, defs=defs, def_reads=def_reads, def_owner=def_owner, rows=rows,
        row_owner=row_owner, ode_vars=ode_vars)

    # ---- templates: one per structure and level ----------------------------------------
    pending = defaultdict(list)  # (level, structure number) -> instances
    kinds = {}
    structures = _Structures()
    units, own_reads = [], []
    for ms in merged:
        dk = [i for u in ms for i in unit_defs[u]]
        units.append((dk, [i for i in dk if i in needed], [r for u in ms for r in unit_rows[u]],
                      ms))
        # the unit reads its own definitions (else substituting them changes nothing)
        own_reads.append(bool(dk) and (len(ms) > 1 or not read_defs[ms[0]].isdisjoint(dk)))
    resolved = iter(_resolved_batches([u for u, r in zip(units, own_reads) if r], defs, rows,
                                      syms, def_reads, read_defs))
    # the other units' outputs as they are, sliced from one concatenation of them all (a
    # CasADi call costs tens of us whatever its size)
    ends, parts = [], []
    for (_, outs_d, rk, _), reads_own in zip(units, own_reads):
        if not reads_own:
            parts += [defs[i] for i in outs_d] + [rows[r] for r in rk]
        ends.append(len(parts))
    plain = ca.vertcat(*parts) if parts else ca.SX(0, 1)
    for k, ((_, outs_d, rk, ms), reads_own) in enumerate(zip(units, own_reads)):
        out = next(resolved) if reads_own else plain[ends[k - 1] if k else 0:ends[k]]
        if out.numel() == 0:
            continue
        # one sort of the unit's graph gives its inputs (in symvar's order) and its print
        free = ca.Function("u", [], [out], {"allow_free": True})
        inputs = free.free_sx()
        slots = []
        for s in inputs:
            h = s.element_hash()
            j = index.get(h)
            slots.append(("v", j) if j is not None else ("h", h))
        key, consts, calls, f = structures.key(level[k], free, inputs, out)
        kinds.setdefault(key, owner_type.get(owners[ms[0]], "Component"))
        pending[key].append({"name": "+".join(owners[u] for u in ms), "slots": slots,
                             "consts": consts, "calls": calls, "f": f, "outs": outs_d,
                             "rows": rk, "unit": k})
    _merge_singletons(pending, kinds)

    # constants that differ between instances of one structure become inputs, read from a
    # constant block of W (units with calls are grouped only when identical, above)
    templates = []  # (level, kind, function, instances, lifted positions)
    for key, inst in pending.items():
        C = np.array([d["consts"] for d in inst], dtype=float).reshape(len(inst), -1)
        bits = C.view(np.int64)
        lift = [j for j in range(C.shape[1]) if np.any(bits[:, j] != bits[0, j])]
        if lift:
            xin, xout = _rebuild(inst[0]["f"], lift)
            f = ca.Function("u", [xin], [xout])
        else:
            f = inst[0]["f"]
        templates.append((key[0], kinds[key], f, inst, lift))


    return _layout(templates, slot=slot, rows=rows, ode_vars=ode_vars, n_fixed=n_fixed,
                   nx=nx, nz=nz, np_=np_)
