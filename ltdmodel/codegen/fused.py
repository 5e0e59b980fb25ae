"""The fused residual and Jacobian: the whole grouped model in two C functions of our own,
run on the calling thread and one worker thread.

The grouped library's ``daeF`` and ``jacF`` were MX graphs (gathers ``W[gather]``,
reshapes, transposes, vertcats around the kernel calls) that CasADi's code generator
wrote as C.  Here one C function does what that graph did, operation for operation, so
the values are the same to the last bit:

* the work vector ``W = [x * nom; z; p; t; constants; group outputs ...]``;
* level after level, each group runs its kernel's loop (the template's instructions,
  :func:`ltdmodel.codegen.kernels.body`) over its lanes, :data:`BLOCK` lanes at a time
  (the padded lanes copies of the last instance, as ``GroupedDAE.expressions`` pads
  them), its inputs read from ``W`` through its index array, and stores its outputs at
  ``W[g.base + c * n_out + r]``;
* ``ode = W[ode_index] * inv`` (``inv = 1.0 / nom`` in double) and ``alg = W[alg_index]``.

The Jacobian function does the same with the "valjac" kernels (outputs and template
Jacobian values from one loop) and then the chain program of
:func:`ltdmodel.codegen.kernels.chain_source`.  The residual kernels read ``W`` through
the index array inside their loop; the Jacobian kernels (ten times fewer calls, the
largest code) from a block buffer gathered before the loop, which gcc compiles several
times faster.  The dispatch file also defines ``dae``, ``daeF`` and ``jacF`` as CasADi's
IDAS interface asks an external oracle for them (:func:`_integrator_functions`), so the
library needs no MX glue.

**Threads.**  The work is cut into phases (:func:`phases`: the levels of the kernels, for
the Jacobian also the levels of the chain program's rows and the final copies), each phase
into tasks (lanes at multiples of :data:`BLOCK`, itself a multiple of
:data:`ltdmodel.codegen.kernels.LANES`, so every instance goes through the same vector code
whichever thread runs it: bit-identical).  The
calling thread and one persistent worker thread claim a phase's tasks by an atomic
counter, and a phase ends when all are done: a late worker (no free core) costs its
wake-up, not a wait.  A waiting thread spins (``THREAD_SPIN_US``, yielding its core every
64 spins) and then blocks on a condition variable.  The worker is started at the first
two-thread call; a forked child (``getpid()`` differs from the one recorded when the
worker started) starts its own, and a call that finds the worker in use (another thread
of the process in the same library) runs alone.  The number of threads is set at run time
by ``NAME_set_threads`` (``ltdmodel.codegen.library`` calls it with ``LTDMODEL_THREADS``):
not part of the library or its cache key.

Each kernel is a C file of its own, named by a hash of its C (:func:`kernel_name`), and
its group's index table is laid out by block (:func:`block_major`), so the C of a
template's kernel does not depend on its group's size: gcc compiles the files in
parallel, and ``ltdmodel.codegen.library`` keeps each compiled kernel in a cache by its C
and flags, so that a new train made of templates compiled before compiles only its
dispatch file (the pool, the tables, the chain program).  The fixed C (the pool, the fill,
a kernel's loop) is in :mod:`ltdmodel.codegen.fused_c`.
"""

import re
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix, kron
from scipy.sparse import eye as speye
from scipy.sparse import vstack as spvstack

from ltdmodel.codegen import kernels, vector_kernels
from ltdmodel.codegen.fused_c import (
    BUFFERED,
    DATA,
    DIRECT,
    HEAD,
    HIDDEN,
    KERNEL,
    POOL,
    VECTOR_KERNEL,
)

#: task kinds (rows of four ints: kind, a, b, c)
GROUP, CHAIN, COPY = 0, 2, 3
#: tasks a phase is cut into (the larger groups into more)
TASKS_PER_PHASE = 8
#: phases at most (a model with more levels keeps the MX path)
MAX_PHASES = 64
#: lanes a kernel runs at a time (a multiple of LANES): its outputs over them (and the
#: Jacobian kernels' gathered inputs) fit the first-level cache
BLOCK = 16


class NotFused(ValueError):
    """The model cannot be fused (a template without a kernel, a group without inputs):
    the library keeps the MX path."""


@dataclass
class FusedGroup:
    """One group as the fused function runs it (for one of the two functions)."""

    index: int  # position in GroupedDAE.groups
    f: ca.Function  # what the kernel evaluates per instance
    n: int  # instances
    lanes: int  # lanes of the kernel (n padded to a multiple of LANES)
    n_out: int  # outputs stored in W
    n_val: int  # Jacobian values stored in A after them (valjac; else 0)
    base: int
    a_offset: int
    gather: np.ndarray  # (n_in, lanes padded to BLOCK) W positions, the last instance's
    uniform: list  # inputs read from the thread's first lane
    level: int
    cost: float  # instructions x lanes, for the schedule


def _groups(model, program, jacobian):
    """The :class:`FusedGroup` list of the residual (``jacobian`` False) or of the
    Jacobian function; raises :class:`NotFused`."""
    out, a_offset = [], 0
    for gi, g in enumerate(model.grouped.groups):
        if not g.n_in:
            continue  # constant outputs: written by the fill (constant_groups)
        var = program.var.get(gi, ()) if jacobian else ()
        f = g.value_and_jacobian(var) if var else g.template
        lanes = kernels.lanes(g.n)
        n_val = g.jacobian_template(var)[1].nnz() if var else 0
        padded = -(-lanes // BLOCK) * BLOCK  # whole blocks: the table's layout (block_major)
        gather = np.hstack([g.gather, np.repeat(g.gather[:, -1:], padded - g.n, axis=1)])
        uniform = [r for r in range(g.n_in) if np.all(g.gather[r] == g.gather[r, 0])]
        out.append(FusedGroup(gi, f, g.n, lanes, g.n_out, n_val, g.base, a_offset, gather,
                              uniform, g.level, float(f.n_instructions() * lanes)))
        a_offset += n_val * g.n
    return out


def constant_groups(model):
    """(W position, value) of the outputs of the groups whose template has no inputs (a
    device with nothing to act on, such as a tail vent valve of a service run): their
    values, computed once here by CasADi as the MX path's graph computes them, are written
    into W with the constants."""
    pos, val = [], []
    for g in model.grouped.groups:
        if g.n_in:
            continue
        out = np.asarray(g.template(ca.DM.zeros(g.template.size1_in(0), 1)), dtype=float)
        out = out.ravel(order="F")
        for c in range(g.n):
            pos.extend(range(g.base + c * g.n_out, g.base + (c + 1) * g.n_out))
            val.extend(out)
    return np.asarray(pos, dtype=int), np.asarray(val, dtype=float)


def _chunks(lo, hi, n, step=1):
    """``[lo, hi)`` in at most ``n`` ranges of about equal length, bounds at multiples of
    ``step`` from ``lo``."""
    blocks = (hi - lo) // step
    n = max(1, min(n, blocks))
    cuts = [lo + step * (blocks * k // n) for k in range(n)] + [hi]
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def phases(groups, levels, chain=None):
    """The fused program's work as phases of tasks (rows kind, a, b, c): one phase per
    level of :data:`GROUP` tasks (group a's lanes b to c, b a multiple of :data:`BLOCK`:
    the index table is by block, :func:`block_major`), then for the Jacobian (``chain``:
    the program's ``ptr``, its row bounds by level or None, the four blocks' sizes) one
    phase per level of :data:`CHAIN` tasks (the chain program's rows b to c) and one of
    :data:`COPY` tasks (block a's entries b to c).
    A phase's tasks may run on either thread in any order (they write apart and read only
    earlier phases); about :data:`TASKS_PER_PHASE` of them, largest first, so that two
    threads share a phase evenly, and one thread alone does all when the other is late."""
    out = []
    for lv in levels:
        # (a: the group's row in the table of groups, which has no constant groups)
        members = [(row, g) for row, g in enumerate(groups) if g.level == lv]
        if not members:
            continue  # a level of constant groups only
        total = sum(g.cost for _, g in members) or 1.0
        tasks = []
        for row, g in members:
            n = round(TASKS_PER_PHASE * g.cost / total)
            for a, b in _chunks(0, g.lanes, n, BLOCK):  # tasks of whole blocks
                tasks.append((g.cost * (b - a) / g.lanes, (GROUP, row, a, b)))
        out.append([t for _, t in sorted(tasks, key=lambda t: -t[0])])
    if chain is not None:
        ptr, bounds, sizes = chain
        if bounds is None:  # rows of unknown levels: one task, in their order
            out.append([(CHAIN, 0, 0, ptr.size - 1)])
        else:
            for lo, hi in zip(bounds[:-1], bounds[1:]):  # about equal non-zeros each
                cuts = np.searchsorted(ptr, np.linspace(ptr[lo], ptr[hi], TASKS_PER_PHASE + 1))
                cuts = sorted({min(max(int(c), lo), hi) for c in cuts} | {lo, hi})
                out.append([(CHAIN, 0, a, b) for a, b in zip(cuts[:-1], cuts[1:])])
        out.append([(COPY, k, a, b) for k, size in enumerate(sizes)
                    for a, b in _chunks(0, size, 2)])
    return out


def _levels_of_rows(program):
    """The chain program's row bounds by level (None when the program does not record
    them: then the rows run in their order as one task)."""
    bounds = getattr(program, "level_rows", None)
    if bounds is None:
        return None
    return [0] + [int(b) for b in bounds]


def sparsity(model):
    """The Jacobian sparsity of the fused residual's outputs (ode, alg) with respect to
    its inputs (t, x, z, p), propagated through the groups' template sparsities level by
    level (what CasADi finds through the MX graph with the kernels' declared patterns)."""
    g = model.grouped
    nx, nz, np_ = g.nx, g.nz, g.np
    n_fixed = nx + nz + np_ + 1
    # columns: t, x, z, p (the inputs' order); W holds x, z, p, t
    cols = np.concatenate([[nx + nz + np_], np.arange(nx + nz + np_)])
    dep = csr_matrix((np.ones(n_fixed), (cols, np.arange(n_fixed))), shape=(n_fixed, n_fixed))
    rows = [dep, csr_matrix((g.constants.size, n_fixed))]
    blocks = {}
    for level in g.levels:
        D = spvstack(rows, format="csr")
        for gi in level:
            grp = g.groups[gi]
            js = ca.jacobian_sparsity(grp.template.call([grp.template.sx_in(0)])[0],
                                      grp.template.sx_in(0))
            S = csr_matrix((np.ones(js.nnz()), (js.row(), js.get_col())), shape=js.shape)
            M = D[grp.gather.ravel(order="F")]
            blocks[gi] = (kron(speye(grp.n, format="csr"), S, format="csr") @ M)
        for gi in level:
            rows.append(blocks[gi])
    D = spvstack(rows, format="csr")
    out = []
    for index in (g.ode_index, g.alg_index):
        R = D[index] if index.size else csr_matrix((0, n_fixed))
        R = R.tocsc()
        parts = []
        for a, b in ((0, 1), (1, 1 + nx), (1 + nx, 1 + nx + nz), (1 + nx + nz, n_fixed)):
            blk = R[:, a:b].tocoo()
            keep = blk.data != 0
            parts.append(ca.Sparsity.triplet(R.shape[0], b - a, blk.row[keep].tolist(),
                                             blk.col[keep].tolist()))
        out.append(parts)
    return out






def source_version():
    """A hash of the fused program's fixed C (part of the library's cache key: a library
    built with other C is not taken for this one)."""
    import hashlib

    return hashlib.sha256((HEAD + POOL + KERNEL + VECTOR_KERNEL + vector_kernels.PRELUDE
                           + str(BLOCK)).encode()).hexdigest()[:16]


def _direct(line):
    """A kernel's statement reading input j of lane c from the block buffer
    (``x[j*BLOCK + c]``) as one reading W through the group's index table (``W[G[j*BLOCK +
    c]]``, G the block's table, :func:`block_major`): the same offsets whatever the
    group's size, so a template's kernel is the same C in every train."""
    m = re.fullmatch(r"(w\d+) = x\[(\d+) \+ c\];", line)
    if not m:
        return line
    return f"{m.group(1)} = W[G[{m.group(2)} + c]];"


def block_major(gather):
    """The index table of a group as the C reads it: block after block of BLOCK lanes,
    in each the rows of its inputs (``gather``: (inputs, lanes), lanes a multiple of
    BLOCK)."""
    n_in, n = gather.shape
    return gather.reshape(n_in, n // BLOCK, BLOCK).transpose(1, 0, 2).ravel()


def kernel_name(text):
    """A kernel's name from its C (written with ``{kernel}`` for its name): a hash of it,
    so that a template's kernel has the same name, and its object file the same cache
    entry, in every train (ltdmodel.codegen.library caches compiled kernels by it)."""
    import hashlib

    return "ltdk_" + hashlib.sha256(text.encode()).hexdigest()[:20]


class _Data:
    """The dispatch file's tables as one block of bytes that the assembler puts into its
    object (``.incbin``), each table a pointer into it: gcc does not parse them as C
    (1.5 MB of C at 848 vehicles, most of the file), and the values are their bytes."""

    TYPES = {"int": np.int32, "casadi_int": np.int64, "casadi_real": np.float64}

    def __init__(self):
        self.parts, self.size = [], 0

    def array(self, ctype, name, values):
        """``#define NAME`` as a pointer to ``values`` (one zero if none) in the block."""
        a = np.asarray(values, dtype=self.TYPES[ctype]).ravel()
        a = a if a.size else np.zeros(1, dtype=self.TYPES[ctype])
        pad = -self.size % 8
        self.parts.append(bytes(pad))
        offset = self.size + pad
        self.parts.append(a.tobytes())
        self.size = offset + a.nbytes
        return f"#define {name} ((const {ctype}*)(LTDP_data + {offset}))\n"

    def bytes(self):
        return b"".join(self.parts)




def _interface(name, ins, outs, work, data, jac=None):
    """CasADi's external-function interface of ``name``: its inputs' and outputs'
    sparsities (``ins``, ``outs``: lists of ca.Sparsity; their tables in ``data``, a
    :class:`_Data`), its work sizes (args, results, reals) and, if given, the Jacobian
    sparsity of output o with respect to input i at ``jac[o][i]`` (CasADi reads it as
    ``jac_NAME_sparsity_out(o * n_in + i)``)."""
    c = []

    def table(fn, sps):
        arrays = "".join(data.array("casadi_int", f"{fn}_s{k}", sp.compress())
                         for k, sp in enumerate(sps))
        cases = "".join(f"    case {k}: return {fn}_s{k};\n" for k in range(len(sps)))
        return arrays + (f"const casadi_int* {fn}(casadi_int i) {{\n  switch (i) {{\n"
                         f"{cases}    default: return 0;\n  }}\n}}\n")

    c.append(f"casadi_int {name}_n_in(void) {{ return {len(ins)}; }}\n"
             f"casadi_int {name}_n_out(void) {{ return {len(outs)}; }}\n")
    c.append(table(f"{name}_sparsity_in", ins))
    c.append(table(f"{name}_sparsity_out", outs))
    if jac is not None:
        c.append(table(f"jac_{name}_sparsity_in", ins))
        c.append(table(f"jac_{name}_sparsity_out", [sp for row in jac for sp in row]))
    n_arg, n_res, n_w = work
    c.append(f"""int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                casadi_int* sz_w) {{
  if (sz_arg) *sz_arg = {n_arg};
  if (sz_res) *sz_res = {n_res};
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = {n_w};
  return 0;
}}
""")
    return "".join(c)


def _names(name, kind, names):
    """CasADi's ``NAME_name_in`` (``kind`` "in") or ``NAME_name_out``."""
    cases = "".join(f'    case {k}: return "{n}";\n' for k, n in enumerate(names))
    return (f"const char* {name}_name_{kind}(casadi_int i) {{\n  switch (i) {{\n{cases}"
            "    default: return 0;\n  }\n}\n")


def _integrator_functions(res_name, jac_name, dense, res_jac, jac_sparsity, work, data):
    """``dae``, ``daeF`` and ``jacF`` as CasADi's IDAS interface asks an external oracle
    for them (ltdmodel.codegen.library's module docstring; inputs t, x, z, p, u, with the
    oracle's names), calls of the fused residual and Jacobian, with the Jacobian
    sparsity of ``dae`` and ``daeF`` (without it CasADi takes an external's as dense):
    the library is this file and the kernels' objects, no MX glue generated and compiled
    after them."""
    u = ca.Sparsity.dense(0, 1)
    ins = [*dense, u]
    ode_alg = dense[1:3]
    empty = ca.Sparsity.dense(0, 1)
    with_u = [[*row, ca.Sparsity(sp.size1(), 0)] for row, sp in zip(res_jac, ode_alg)]
    dae_jac = with_u + [[ca.Sparsity(0, sp.size1()) for sp in ins]] * 2
    n_res, n_jac = work
    c = []
    for name, call, outs, out_names, jac, n_out, n_w in (
            ("dae", res_name, [*ode_alg, empty, empty], ("ode", "alg", "quad", "zero"),
             dae_jac, 4, n_res),
            ("daeF", res_name, ode_alg, ("ode", "alg"), with_u, 2, n_res),
            ("jacF", jac_name, jac_sparsity, ("jac_ode_x", "jac_alg_x", "jac_ode_z",
                                              "jac_alg_z"), None, 4, n_jac)):
        c.append(_interface(name, ins, outs, (5, n_out, n_w), data, jac))
        c.append(_names(name, "in", ("t", "x", "z", "p", "u")))
        c.append(_names(name, "out", out_names))
        c.append(f"int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw,\n"
                 f"         casadi_real* w, int mem) {{\n"
                 f"  return {call}(arg, res, iw, w, mem);\n}}\n")
    return "".join(c)


def _buffer(groups):
    """The size of a thread's block buffer: the largest group's inputs and outputs (with
    its Jacobian values) over BLOCK lanes."""
    return BLOCK * max(g.gather.shape[0] + g.n_out + g.n_val for g in groups)


@dataclass
class Program:
    """The fused program's C files and what the library needs to know of them."""

    files: dict  # file name -> C source
    kinds: dict  # file name -> "res", "jac" (a kernel's, named by its C) or "dispatch"
    labels: dict  # file name -> what it is, for reports ("WedgeSpringGear_1 res", ...)
    data: dict  # file name -> bytes: the dispatch file's tables (its .incbin)
    residual: str  # external names
    jacobian: str
    set_threads: str


def _kernel_text(f, kind, maths):
    """The C of one kernel (its name written ``{kernel}``) and its inputs' declaration:
    on vectors (:mod:`ltdmodel.codegen.vector_kernels`) where ``maths`` (the libmvec
    functions it may call, None without AVX2) allows, else the loop under ``omp simd``
    (the same values: that module's docstring)."""
    # the residual's inputs read from W through the index table in the loop (DIRECT)
    inputs = DIRECT if kind == "res" else BUFFERED
    if maths is not None and kind == "res":  # the Jacobian's: lanes past n not gathered
        try:
            decl, lines, called = vector_kernels.body(f, BLOCK, maths, direct=True)
            return vector_kernels.PRELUDE + vector_kernels.declarations(called) + \
                VECTOR_KERNEL.format(name="{kernel}", decl=decl, inputs=inputs,
                                     stmts="\n    ".join(lines)), inputs
        except kernels.Unsupported:
            pass  # the loop form, which gcc vectorises as far as it can
    # every input read per lane: hoisted out of the loop, what depends only on uniform
    # inputs would be computed by scalar maths, which rounds differently from the vector
    # maths the kernels of the MX path use for it
    try:
        decl, lines = kernels.body(f, BLOCK)
    except kernels.Unsupported as err:
        raise NotFused(str(err)) from None
    if kind == "res":
        lines = [_direct(ln) for ln in lines]
    return kernels.PRELUDE + kernels.declarations() + KERNEL.format(
        name="{kernel}", decl=decl, lanes=kernels.LANES, inputs=inputs,
        stmts="\n      ".join(lines)), inputs


def _kernel_files(gd, funcs, maths=None):
    """One C file per kernel, named by its C: ``(files, kinds, labels, declarations,
    names)``, ``names[group index, kind]`` the kernel's C name; ``maths``: see
    :func:`_kernel_text`."""
    files, kinds, labels, decls, names = {}, {}, {}, {}, {}
    for fr, fj in zip(funcs["res"], funcs["jac"]):
        for kind, fg in (("res", fr), ("jac", fj)):
            if kind == "jac" and fg.f is fr.f:
                continue  # no derivative: the residual's kernel
            # one file per kernel, named by its C: compiled in parallel, and the same
            # template in another train is the same file (no group size in it)
            text, inputs = _kernel_text(fg.f, kind, maths)
            kname = f"{kernel_name(text)}_{kind}"
            files[f"{kname}.c"] = text.replace("{kernel}", kname)
            kinds[f"{kname}.c"] = kind
            labels.setdefault(f"{kname}.c", f"{gd.groups[fg.index].name} {kind}")
            names[fg.index, kind] = kname
            decls[kname] = (f"{HIDDEN} void {kname}({inputs}, casadi_real* restrict y, "
                            "casadi_int n);\n")
    return files, kinds, labels, decls, names


def _model_tables(model, jp, funcs, arr):
    """The dispatch file's tables of the model (scales, constants, constant groups, index
    tables, the chain program), each ``arr``'s pointer into the data block."""
    gd = model.grouped
    nom = np.asarray(model.state_nominal, dtype=float)
    out = [arr("casadi_real", "LTDP_nom", nom),
           arr("casadi_real", "LTDP_inv", 1.0 / nom),
           arr("casadi_real", "LTDP_constants", gd.constants),
           arr("int", "LTDP_ode", gd.ode_index), arr("int", "LTDP_alg", gd.alg_index),
           f"#define LTDP_nx {gd.nx}\n#define LTDP_nz {gd.nz}\n#define LTDP_np {gd.np}\n"
           f"#define LTDP_nconst {gd.constants.size}\n"]
    cpos, cval = constant_groups(model)
    out += [arr("int", "LTDP_cpos", cpos), arr("casadi_real", "LTDP_cval", cval),
            f"#define LTDP_ncgroup {cpos.size}\n"]
    for g in funcs["res"]:
        out.append(arr("int", f"LTDP_G{g.index}", block_major(g.gather)))
    # the chain program (kernels.chain_source's, its rows by level)
    out += [arr("casadi_real", "LTDP_bstart", jp.start), arr("int", "LTDP_ptr", jp.ptr),
            arr("int", "LTDP_ia", jp.ia), arr("int", "LTDP_ib", jp.ib),
            f"#define LTDP_n0 {jp.start.size}\n"]
    for k in range(4):
        out += [arr("int", f"LTDP_take{k}", jp.take[k]),
                arr("casadi_real", f"LTDP_scale{k}", jp.scale[k])]
    out.append("static const int* LTDP_take[4] = {LTDP_take0, LTDP_take1, LTDP_take2, "
               "LTDP_take3};\nstatic const casadi_real* LTDP_scale[4] = {LTDP_scale0, "
               "LTDP_scale1, LTDP_scale2, LTDP_scale3};\n")
    return out


def _schedules(gd, jp, funcs, names, arr):
    """Each function's table of groups and its phases of tasks: ``(C, work, phases)``,
    ``work[kind]`` the sizes of W, the two threads' block buffers, the Jacobian values and
    the chain buffer, ``phases[kind]`` their count."""
    levels = sorted({g.level for g in gd.groups})
    out, work, tables = [], {}, {}
    res_f = {g.index: g.f for g in funcs["res"]}
    for kind, groups in funcs.items():
        size = _buffer(groups)
        rows = []
        for g in groups:
            kname = names[g.index, "res" if kind == "res" or g.f is res_f[g.index]
                          else "jac"]
            pair = f"0, {kname}" if kname.endswith("_res") else f"{kname}, 0"
            rows.append(f"  {{{pair}, {g.n}, {g.lanes}, {g.gather.shape[0]}, {g.n_out}, "
                        f"{g.n_val}, {g.base}, {g.a_offset}, LTDP_G{g.index}}}")
        out.append(f"static const LTDP_group_t LTDP_g{kind}[{len(rows)}] = {{\n"
                   + ",\n".join(rows) + "\n};\n")
        chain = None
        if kind == "jac":
            chain = (jp.ptr, _levels_of_rows(jp), [t.size for t in jp.take])
        ph = phases(groups, levels, chain)
        if len(ph) > MAX_PHASES:
            raise NotFused(f"{len(ph)} phases, more than {MAX_PHASES}")
        flat = [v for tasks in ph for task in tasks for v in task]
        out += [arr("int", f"LTDP_t{kind}", flat),
                arr("int", f"LTDP_e{kind}", np.cumsum([len(t) for t in ph]))]
        tables[kind] = len(ph)
        n_values = jp.n_values if kind == "jac" else 0
        n_buffer = jp.n_buffer if kind == "jac" else 0
        work[kind] = (gd.n_work, 2 * size, max(n_values, 1) if kind == "jac" else 0, n_buffer)
    return out, work, tables


def program(model, jacobian_program, name, maths=None):
    """The fused residual ``NAME_res(t, x, z, p) -> (ode, alg)`` and Jacobian
    ``NAME_jac(t, x, z, p) -> (ode/x, alg/x, ode/z, alg/z)`` of ``model`` (scaled as
    :meth:`Model.dae`; ``jacobian_program``: its :class:`JacobianProgram`) as C files:
    one per kernel (a template's residual, and its outputs and Jacobian values if it has
    a derivative) and one of the dispatch (pool, index tables, chain).  Raises
    :class:`NotFused` when a template has no kernel.  ``maths``: the libmvec functions a
    kernel written on vectors may call (:func:`ltdmodel.codegen.vector_kernels.available`;
    None: every kernel in the loop form)."""
    gd = model.grouped
    jp = jacobian_program
    nx, nz, np_ = gd.nx, gd.nz, gd.np
    funcs = {"res": _groups(model, jp, False), "jac": _groups(model, jp, True)}
    files, kinds, labels, decls, names = _kernel_files(gd, funcs, maths)
    data = _Data()
    out = [HEAD.replace("{block}", str(BLOCK)), "".join(decls.values()), DATA]
    out += _model_tables(model, jp, funcs, data.array)
    schedules, work, tables = _schedules(gd, jp, funcs, names, data.array)
    out += schedules
    out.append(POOL)

    def job(kind):
        W, size, n_a, _ = work[kind]
        a = f"w + {W + size}" if kind == "jac" else "0"
        b = f"w + {W + size + n_a}" if kind == "jac" else "0"
        return (f"  LTDP_job job = {{LTDP_g{kind}, LTDP_t{kind}, LTDP_e{kind}, "
                f"{tables[kind]}, w, {{w + {W}, w + {W + size // 2}}}, {a}, {b}, res}};\n"
                "  for (i = 0; i < LTDP_MAX_PHASES; ++i) {\n"
                "    atomic_init(&job.next[i], 0);\n    atomic_init(&job.done[i], 0);\n  }\n")

    dense = [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(nx, 1), ca.Sparsity.dense(nz, 1),
             ca.Sparsity.dense(np_, 1)]
    res_name, jac_name = f"{name}_res", f"{name}_jac"
    res_jac = sparsity(model)
    out.append(_interface(res_name, dense, dense[1:3], (4, 2, sum(work["res"][:2])), data,
                          res_jac))
    out.append(f"""int {res_name}(const casadi_real** arg, casadi_real** res, casadi_int* iw,
           casadi_real* w, int mem) {{
  casadi_int i;
{job("res")}  LTDP_fill(arg, w);
  LTDP_dispatch(&job);
  if (res[0]) for (i = 0; i < LTDP_nx; ++i) res[0][i] = w[LTDP_ode[i]] * LTDP_inv[i];
  if (res[1]) for (i = 0; i < LTDP_nz; ++i) res[1][i] = w[LTDP_alg[i]];
  return 0;
}}
""")
    out.append(_interface(jac_name, dense, jp.sparsity, (4, 4, sum(work["jac"])), data))
    out.append(f"""int {jac_name}(const casadi_real** arg, casadi_real** res, casadi_int* iw,
           casadi_real* w, int mem) {{
  casadi_int i;
{job("jac")}  LTDP_fill(arg, w);
  for (i = 0; i < LTDP_n0; ++i) job.B[i] = LTDP_bstart[i];
  LTDP_dispatch(&job);
  return 0;
}}
""")
    out.append(_integrator_functions(res_name, jac_name, dense, res_jac, jp.sparsity,
                                     (sum(work["res"][:2]), sum(work["jac"])), data))
    files[f"{name}_fused.c"] = "".join(out).replace("LTDP_", f"{name}_")
    kinds[f"{name}_fused.c"] = "dispatch"
    labels[f"{name}_fused.c"] = "dispatch"
    return Program(files, kinds, labels, {f"{name}_data.bin": data.bytes()}, res_name,
                   jac_name, f"{name}_set_threads")
