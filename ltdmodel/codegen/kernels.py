"""Vectorised C kernels: a template SX Function evaluated over all its instances in one
loop that the C compiler turns into SIMD code.

CasADi's generated ``f.map(n, "serial")`` calls the per-instance function through pointer
arrays in its loop, and gcc neither inlines nor vectorises it.  Here the template's
instruction list is written out as the body of that loop, under ``#pragma omp simd``:
one local per SX work variable, input ``k`` of instance ``c`` read at ``x[k*n + c]`` and
output ``r`` written at ``y[r*n + c]`` (the transposed layout: one contiguous column per
input, as gcc vectorises only unit-stride loads here; ``GroupedDAE.expressions`` gathers
into it).  The maths functions are declared ``omp declare simd``, so gcc calls glibc's
vector maths library (libmvec: ``_ZGVdN4v_exp`` and so on), four instances at a time
with AVX2.

The operations are the template's, in its order.  The compiler flags change no value:
``-ffp-contract=off`` (no fused multiply-add), ``-fno-math-errno`` (sqrt needs no errno
branch), ``-fno-trapping-math`` (selects may be evaluated on both sides; no trap is
enabled).  ``fmax``, ``fmin`` and ``sign`` are written as selects with C99's NaN
semantics, since gcc has no vector form of the library calls.  The one difference from
CasADi's own code is libmvec's exp, log, log1p, tanh, pow, ... (within 4 ulp, against
glibc's scalar functions' 1 ulp; tests/codegen/test_kernels.py bounds the effect).

Each kernel has CasADi's external-function interface (``NAME``, ``NAME_n_in``,
``NAME_sparsity_in``, ``NAME_work``, ...), so ``casadi.external(NAME, lib)`` stands in an
MX graph where ``template.map(n)`` stood (transposed), and CasADi's code generator emits a
plain call to ``NAME`` for it; the kernels' object file is linked into the same library
(ltdmodel.codegen.library).
"""

import hashlib
import json
import math
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ltdmodel.config import KERNEL_FLAGS, cache_dir, codegen_enabled


class Unsupported(ValueError):
    """The template uses an operation the emitter does not write (CasADi's map is used)."""


_BINARY = {
    ca.OP_ADD: "({a}+{b})", ca.OP_SUB: "({a}-{b})", ca.OP_MUL: "({a}*{b})",
    ca.OP_DIV: "({a}/{b})", ca.OP_POW: "pow({a},{b})", ca.OP_CONSTPOW: "pow({a},{b})",
    # fmax/fmin as selects (the NaN-ignoring C99 semantics): gcc has no vector fmax
    ca.OP_FMIN: "(({a}<{b} || {b}!={b}) ? {a} : {b})",
    ca.OP_FMAX: "(({a}>{b} || {b}!={b}) ? {a} : {b})", ca.OP_ATAN2: "atan2({a},{b})",
    ca.OP_LT: "(casadi_real)({a}<{b})", ca.OP_LE: "(casadi_real)({a}<={b})",
    ca.OP_EQ: "(casadi_real)({a}=={b})", ca.OP_NE: "(casadi_real)({a}!={b})",
    ca.OP_AND: "(casadi_real)({a}&&{b})", ca.OP_OR: "(casadi_real)({a}||{b})",
    ca.OP_IF_ELSE_ZERO: "({a}?{b}:0)", ca.OP_COPYSIGN: "copysign({a},{b})",
    ca.OP_FMOD: "fmod({a},{b})", ca.OP_HYPOT: "hypot({a},{b})",
}
_UNARY = {
    ca.OP_NEG: "(-{a})", ca.OP_SQ: "({a}*{a})", ca.OP_TWICE: "(2.*{a})",
    ca.OP_INV: "(1./{a})", ca.OP_SQRT: "sqrt({a})", ca.OP_FABS: "fabs({a})",
    # sign as arithmetic on comparisons (nested selects defeat gcc's if-conversion)
    ca.OP_SIGN: "({a}!={a} ? {a} : (casadi_real)({a}>0) - (casadi_real)({a}<0))",
    ca.OP_NOT: "(casadi_real)(!{a})",
    ca.OP_FLOOR: "floor({a})", ca.OP_CEIL: "ceil({a})",
    ca.OP_EXP: "exp({a})", ca.OP_LOG: "log({a})", ca.OP_LOG1P: "log1p({a})",
    ca.OP_EXPM1: "expm1({a})", ca.OP_SIN: "sin({a})", ca.OP_COS: "cos({a})",
    ca.OP_TAN: "tan({a})", ca.OP_TANH: "tanh({a})", ca.OP_SINH: "sinh({a})",
    ca.OP_COSH: "cosh({a})", ca.OP_ASIN: "asin({a})", ca.OP_ACOS: "acos({a})",
    ca.OP_ATAN: "atan({a})", ca.OP_ASINH: "asinh({a})", ca.OP_ACOSH: "acosh({a})",
    ca.OP_ATANH: "atanh({a})", ca.OP_ERF: "erf({a})",
}
#: maths functions with a libmvec vector variant (glibc >= 2.35), declared ``omp declare
#: simd`` so the loop can call them on a vector of instances
VECTOR_MATHS = ("exp", "log", "log1p", "expm1", "pow", "sin", "cos", "tan", "tanh",
                "sinh", "cosh", "asin", "acos", "atan", "asinh", "acosh", "atanh",
                "atan2", "erf", "hypot")


def c_const(v):
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return repr(float(v))


def body(f, n, x="x", y="y", uniform=()):
    """``(declaration, statements)``: C computing, for instance ``c`` of ``n``, the outputs
    ``y[r*n + c]`` of the SX Function ``f`` (one dense input, one dense output) from its
    inputs ``x[k*n + c]``; raises :class:`Unsupported` for an operation this module does
    not write (calls included).  ``uniform``: inputs equal for every instance (parameters
    shared by the group, time), read from instance 0, so the compiler hoists what depends
    only on them out of the loop: evaluated once per call, not once per instance.
    ``x`` may also be a list of (array name, count): the input read from several arrays
    of that layout in turn (a derivative kernel's nominal inputs, then its seeds)."""
    if f.n_in() != 1 or f.n_out() != 1 or not f.sparsity_in(0).is_dense() \
            or not f.sparsity_out(0).is_dense():
        raise Unsupported(f"{f.name()}: one dense input and one dense output expected")
    where = []  # input index -> (array, index in it)
    for name, count in ([(x, f.nnz_in(0))] if isinstance(x, str) else x):
        where += [(name, j) for j in range(count)]
    lines, used = [], set()
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            arr, j = where[i[1]]
            at = f"{j * n}" if i[1] in uniform else f"{j * n} + c"
            lines.append(f"w{o[0]} = {arr}[{at}];")
        elif op == ca.OP_OUTPUT:
            lines.append(f"{y}[{o[1] * n} + c] = w{i[0]};")
        elif op == ca.OP_CONST:
            lines.append(f"w{o[0]} = {c_const(f.instruction_constant(k))};")
        elif op in _UNARY:
            lines.append(f"w{o[0]} = " + _UNARY[op].format(a=f"w{i[0]}") + ";")
        elif op in _BINARY:
            lines.append(f"w{o[0]} = " + _BINARY[op].format(a=f"w{i[0]}", b=f"w{i[1]}") + ";")
        else:
            raise Unsupported(f"{f.name()}: SX operation {op} is not written by "
                              "ltdmodel.codegen.kernels")
        if op != ca.OP_OUTPUT:
            used.add(o[0])
    decl = ("casadi_real " + ", ".join(f"w{j}" for j in sorted(used)) + ";") if used else ""
    return decl, lines


def declarations():
    """The ``omp declare simd`` declarations of the maths functions, each under its own
    macro (``LTD_VM_exp``, ...: :func:`vector_flags` defines those this machine's libmvec
    has)."""
    out = []
    for fn in VECTOR_MATHS:
        args = "double, double" if fn in ("pow", "atan2", "hypot") else "double"
        out += [f"#ifdef LTD_VM_{fn}", "#pragma omp declare simd notinbranch",
                f"double {fn}({args});", "#endif"]
    return "\n".join(out) + "\n"


PRELUDE = ("#include <math.h>\n#ifndef casadi_real\n#define casadi_real double\n#endif\n"
           "#ifndef casadi_int\n#define casadi_int long long int\n#endif\n")

_TEMPLATE = """
static const casadi_int {name}_s_in[3] = {{{n}, {n_in}, 1}};
static const casadi_int {name}_s_out[3] = {{{n}, {n_out}, 1}};
static const casadi_int {name}_s_jac[] = {{{jac}}};
casadi_int {name}_n_in(void) {{ return 1; }}
casadi_int {name}_n_out(void) {{ return 1; }}
const casadi_int* {name}_sparsity_in(casadi_int i) {{ return i == 0 ? {name}_s_in : 0; }}
const casadi_int* {name}_sparsity_out(casadi_int i) {{ return i == 0 ? {name}_s_out : 0; }}
const casadi_int* jac_{name}_sparsity_in(casadi_int i) {{ return i == 0 ? {name}_s_in : 0; }}
const casadi_int* jac_{name}_sparsity_out(casadi_int i) {{ return i == 0 ? {name}_s_jac : 0; }}
int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                casadi_int* sz_w) {{
  if (sz_arg) *sz_arg = 1;
  if (sz_res) *sz_res = 1;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = 0;
  return 0;
}}
int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w,
           int mem) {{
  const casadi_real* restrict x = arg[0];
  casadi_real* restrict y = res[0];
  casadi_int c;
  if (!y) return 0;
  #pragma omp simd
  for (c = 0; c < {n}; ++c) {{
    {decl}
      {stmts}
  }}
  return 0;
}}
"""


_DERIVATIVE = """
static const casadi_int {name}_s_x[3] = {{{n}, {n_x}, 1}};
static const casadi_int {name}_s_y[3] = {{{n}, {n_y}, 1}};
static const casadi_int {name}_s_s[3] = {{{n}, {n_s}, 1}};
static const casadi_int {name}_s_r[3] = {{{n}, {n_r}, 1}};
casadi_int {name}_n_in(void) {{ return 3; }}
casadi_int {name}_n_out(void) {{ return 1; }}
const casadi_int* {name}_sparsity_in(casadi_int i) {{
  return i == 0 ? {name}_s_x : i == 1 ? {name}_s_y : i == 2 ? {name}_s_s : 0;
}}
const casadi_int* {name}_sparsity_out(casadi_int i) {{ return i == 0 ? {name}_s_r : 0; }}
int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                casadi_int* sz_w) {{
  if (sz_arg) *sz_arg = 3;
  if (sz_res) *sz_res = 1;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = {n_zero};
  return 0;
}}
int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w,
           int mem) {{
  const casadi_real* restrict x;
  const casadi_real* restrict s;
  casadi_real* restrict y = res[0];
  casadi_int c;
  if (!y) return 0;
  /* a null argument is zero (CasADi's convention) */
  if (!arg[0] || !arg[2]) for (c = 0; c < {n_zero}; ++c) w[c] = 0;
  x = arg[0] ? arg[0] : w;
  s = arg[2] ? arg[2] : w;
  #pragma omp simd
  for (c = 0; c < {n}; ++c) {{
    {decl}
      {stmts}
  }}
  return 0;
}}
"""


def derivative_kernels(f, n, name, uniform=(), kinds=("fwd1", "adj1")):
    """C of ``fwd1_NAME`` and ``adj1_NAME``: the forward and reverse directional
    derivatives of the kernel ``NAME`` of ``f`` over ``n`` lanes, under the names and
    with the signature (inputs: nominal input, nominal output, seed; output: the
    sensitivity) by which CasADi finds an external's derivatives, so that CasADi's
    algorithmic differentiation of an MX graph calling the kernel calls these vectorised
    loops too.  Each is the body of an SX Function of ``[input; seed]`` per instance."""
    x = f.sx_in(0)
    out = f.call([x])[0]
    n_x, n_y = f.nnz_in(0), f.nnz_out(0)
    parts = []
    for kind, n_s, n_r in [k for k in (("fwd1", n_x, n_y), ("adj1", n_y, n_x))
                           if k[0] in kinds]:
        seed = ca.SX.sym("s", n_s)
        sens = ca.jtimes(out, x, seed, kind == "adj1")
        g = ca.Function(f"{kind}_{f.name()}", [ca.vertcat(x, seed)], [sens])
        decl, lines = body(g, n, x=[("x", n_x), ("s", n_s)], uniform=uniform)
        parts.append(_DERIVATIVE.format(name=f"{kind}_{name}", n=n, n_x=n_x, n_y=n_y,
                                        n_s=n_s, n_r=n_r, n_zero=n * max(n_x, n_s),
                                        decl=decl, stmts="\n      ".join(lines)))
    return "".join(parts)


def jacobian_sparsity(f, n):
    """The sparsity of d out / d in of ``f`` mapped over ``n`` instances in the kernel's
    layout (entry ``(r*n + c, k*n + c)`` where the template's output r depends on its
    input k), so that CasADi propagates the true pattern through the kernel (without it
    an external function counts as dense)."""
    js = ca.jacobian_sparsity(f.call([f.sx_in(0)])[0], f.sx_in(0))
    r, k = np.array(js.row()), np.array(js.get_col())
    c = np.arange(n)
    rows = (r[:, None] * n + c).ravel().tolist()
    cols = (k[:, None] * n + c).ravel().tolist()
    return ca.Sparsity.triplet(f.nnz_out(0) * n, f.nnz_in(0) * n, rows, cols)


def source(kernels, derivatives=(), kinds=("fwd1", "adj1")):
    """One C file of several kernels: ``kernels`` is a list of (f, n, name) or (f, n,
    name, uniform inputs); ``derivatives``: the names of those to write with their
    :func:`derivative_kernels` of ``kinds``."""
    parts = [PRELUDE, declarations()]
    for f, n, name, *uniform in kernels:
        uniform = set(uniform[0]) if uniform else ()
        decl, lines = body(f, n, uniform=uniform)
        jac = ", ".join(map(str, jacobian_sparsity(f, n).compress()))
        parts.append(_TEMPLATE.format(name=name, n=n, n_in=f.nnz_in(0),
                                      n_out=f.nnz_out(0), decl=decl, jac=jac,
                                      stmts="\n      ".join(lines)))
        if name in derivatives:
            parts.append(derivative_kernels(f, n, name, uniform, kinds))
    return "".join(parts)


#: the kernels run over a multiple of this many lanes (the widest vector used: 4 doubles
#: with AVX2), the instances padded with copies of the last one, so that every instance
#: goes through the same vector code: a scalar remainder loop would call glibc's scalar
#: maths, which rounds differently from libmvec's, and two instances with equal inputs (a
#: trailing locomotive and its master) would differ in the last bit
LANES = 4


def lanes(n):
    """The number of lanes a kernel over ``n`` instances runs."""
    return -(-n // LANES) * LANES


_PROBED = {}
#: version of the probe's record on disk (part of its file name)
PROBE_VERSION = 1


def _cpu_has(flag):
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return any(line.startswith("flags") and flag in line.split() for line in
               text.splitlines())


def vector_flags(compiler="gcc"):
    """``(flags, libs)`` for the kernels on this machine, probed once per compiler: AVX2
    when the CPU has it, and libmvec's vector maths for the functions a test kernel
    calling them compiles and links with (all of :data:`VECTOR_MATHS`, glibc >= 2.35, or
    the classic exp, log, pow, sin, cos; linked with ``-z defs`` so that a missing vector
    symbol fails the build, not a run), else scalar maths in the vectorised loop.  The
    result is kept in the cache folder (:func:`_probe_record`), so a process does not
    run the probe's two compilations again (about 0.26 s); on a cold cache
    :func:`prefetch_vector_flags` starts them while the train is built."""
    if compiler in _PROBED:
        return _PROBED[compiler]
    if compiler in _PREFETCH:  # the probe started by prefetch_vector_flags: its result
        _PREFETCH[compiler].join()
        if compiler in _PROBED:
            return _PROBED[compiler]
    record = _probe_record(compiler)
    try:  # probed before on this machine with this compiler: its record (two gcc runs less)
        flags, libs = json.loads(record.read_text())
        _PROBED[compiler] = (tuple(flags), tuple(libs))
        return _PROBED[compiler]
    except (OSError, ValueError, TypeError):
        pass
    return _probed(compiler, record, _probe_sources())


def _probed(compiler, record, sources):
    """The probe of ``sources`` (:func:`_probe_sources`) run, its result kept in
    ``_PROBED`` and written to ``record``."""
    chosen = _probe(compiler, sources)
    _PROBED[compiler] = chosen
    try:
        record.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=record.parent, prefix=record.name + ".")
        with os.fdopen(fd, "w") as out:
            json.dump(chosen, out)
        os.replace(tmp, record)  # atomic: a concurrent run reads all or nothing
    except OSError:
        pass  # a read-only cache: probed again next time
    return chosen


def likely_vector_flags(compiler="gcc"):
    """:func:`vector_flags` unless :func:`prefetch_vector_flags`' probe is running, then
    what it chooses on a machine that has all it tries first (its first candidate),
    without waiting for it: for work done ahead (:mod:`ltdmodel.codegen.ahead`), checked
    against the probe's choice before it is used."""
    thread = _PREFETCH.get(compiler)
    if thread is None or not thread.is_alive():
        return vector_flags(compiler)
    flags, libs, _ = _probe_sources()[0]
    return tuple(flags), tuple(libs)


#: the probes running in the background (prefetch_vector_flags): compiler -> its thread
_PREFETCH = {}


def prefetch_vector_flags(compiler="gcc"):
    """Start :func:`vector_flags`'s probe in a thread of its own when its record is not in
    the cache folder (a cold cache): its gcc runs then overlap the train's construction
    and the compile passes, on the second CPU, instead of adding to the build.  Its C is
    written here, the thread only runs the compiler (CasADi is called from one thread).
    Nothing to do when the probe is known, there is no compiler or the compiled path is
    off (``LTDMODEL_CODEGEN=0``)."""
    if compiler in _PROBED or compiler in _PREFETCH or not codegen_enabled() \
            or shutil.which(compiler) is None:
        return
    record = _probe_record(compiler)
    if record.exists():
        return
    import threading

    sources = _probe_sources()
    thread = threading.Thread(target=_probed, args=(compiler, record, sources),
                              name="ltdmodel-probe", daemon=True)
    _PREFETCH[compiler] = thread
    thread.start()


def compiler_identity(compiler):
    """What names the compiler's executable: its path, size and time (a compiler upgraded
    in place is another one)."""
    path = shutil.which(compiler) or compiler
    try:
        st = os.stat(path)
        return (os.path.realpath(path), st.st_size, st.st_mtime_ns)
    except OSError:
        return (path,)


def _probe_record(compiler):
    """The file of the probe's result in the cache folder, named by what decides it: the
    compiler's executable (its path, size and time), the CPU's AVX2, the C library's
    version, the kernels' flags and maths functions."""
    ident = (PROBE_VERSION, compiler_identity(compiler), _cpu_has("avx2"),
             platform.libc_ver(), KERNEL_FLAGS, VECTOR_MATHS)
    return cache_dir() / f"probe_{hashlib.sha256(repr(ident).encode()).hexdigest()[:16]}.json"


def _probe_sources():
    """The probe's candidates, the first that compiles and links chosen: ``(flags, libs,
    C)`` each (AVX2 when the CPU has it, then baseline; all of VECTOR_MATHS, then the
    classic five, then none)."""
    isas = [("-mavx2",), ()] if _cpu_has("avx2") else [()]
    sets = [VECTOR_MATHS, ("exp", "log", "pow", "sin", "cos")]
    out = []
    for isa, fns in [(isa, fns) for isa in isas for fns in sets] + [((), ())]:
        x = ca.SX.sym("x", 2)
        calls = [getattr(ca, "power" if fn == "pow" else fn)(x[0], x[1])
                 if fn in ("pow", "atan2", "hypot") else getattr(ca, fn)(x[0])
                 for fn in fns]
        probe = ca.Function("probe", [x], [ca.vertcat(x[0], *calls)])
        flags = KERNEL_FLAGS + isa + tuple(f"-DLTD_VM_{fn}" for fn in fns)
        libs = ("-Wl,-z,defs", "-lmvec", "-lm") if fns else ("-lm",)
        out.append((flags, libs, source([(probe, 8, "probe")])))
    return out


def _probe(compiler, sources):
    """The probe itself: the test kernels of ``sources`` compiled and linked in turn (see
    :func:`vector_flags`); the first that builds is chosen."""
    with tempfile.TemporaryDirectory() as tmp:
        for flags, libs, text in sources:
            src = os.path.join(tmp, "probe.c")
            Path(src).write_text(text)
            obj, so = os.path.join(tmp, "p.o"), os.path.join(tmp, "p.so")
            ok = all(subprocess.run(cmd, capture_output=True).returncode == 0 for cmd in (
                [compiler, "-O2", *flags, "-fPIC", "-c", src, "-o", obj],
                [compiler, "-shared", obj, "-o", so, *libs]))
            if ok:
                return flags, libs
    return (), ("-lm",)


def describe(compiler="gcc"):
    """What the kernels of this machine use, for logs and ``Result.stats``."""
    flags, libs = vector_flags(compiler)
    parts = ["AVX2" if "-mavx2" in flags else "baseline SIMD",
             "libmvec" if "-lmvec" in libs else "scalar maths"]
    return "vectorised kernels (" + ", ".join(parts) + ")"


def c_array(ctype, name, values, fmt=str):
    values = list(values) or [0]
    return f"static const {ctype} {name}[{len(values)}] = {{" + ",".join(
        map(fmt, values)) + "};\n"


def chain_source(program, name):
    """C source of ``name``: the Jacobian of the grouped model from its templates'
    Jacobian values, by the index arrays of a
    :class:`ltdmodel.compiler.grouping.JacobianProgram` (input: the values, dense; outputs: the
    four blocks ode/x, alg/x, ode/z, alg/z with the program's sparsity)."""
    n0, nbuf, nval = program.start.size, program.n_buffer, max(program.n_values, 1)
    out = [f"\n/* {name}: Jacobian by the chain rule over the levels */\n",
           c_array("casadi_real", f"{name}_start", program.start, c_const),
           c_array("int", f"{name}_ptr", program.ptr),
           c_array("int", f"{name}_ia", program.ia),
           c_array("int", f"{name}_ib", program.ib),
           f"static const casadi_int {name}_s_in[3] = {{{nval}, 1, 1}};\n"]
    for k in range(4):
        out.append(c_array("casadi_int", f"{name}_s{k}", program.sparsity[k].compress()))
        out.append(c_array("int", f"{name}_take{k}", program.take[k]))
        out.append(c_array("casadi_real", f"{name}_scale{k}", program.scale[k], c_const))
    n_t = program.ptr.size - 1
    copies = "".join(
        f"  if (res[{k}]) for (i = 0; i < {program.take[k].size}; ++i) "
        f"res[{k}][i] = B[{name}_take{k}[i]] * {name}_scale{k}[i];\n" for k in range(4))
    cases = "".join(f"    case {k}: return {name}_s{k};\n" for k in range(4))
    out.append(f"""\
casadi_int {name}_n_in(void) {{ return 1; }}
casadi_int {name}_n_out(void) {{ return 4; }}
const casadi_int* {name}_sparsity_in(casadi_int i) {{ return i == 0 ? {name}_s_in : 0; }}
const casadi_int* {name}_sparsity_out(casadi_int i) {{
  switch (i) {{
{cases}    default: return 0;
  }}
}}
int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                casadi_int* sz_w) {{
  if (sz_arg) *sz_arg = 1;
  if (sz_res) *sz_res = 4;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = {nbuf};
  return 0;
}}
int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* B,
           int mem) {{
  const casadi_real* A = arg[0];
  int i, j, t;
  for (i = 0; i < {n0}; ++i) B[i] = {name}_start[i];
  for (t = 0; t < {n_t}; ++t) {{
    casadi_real acc = 0;
    for (j = {name}_ptr[t]; j < {name}_ptr[t + 1]; ++j) acc += A[{name}_ia[j]] * B[{name}_ib[j]];
    B[{n0} + t] = acc;
  }}
{copies}  return 0;
}}
""")
    return "".join(out)
