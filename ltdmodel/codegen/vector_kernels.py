"""A fused program's residual kernel written with explicit AVX2 vectors.

:mod:`ltdmodel.codegen.kernels` writes a kernel as a scalar loop under ``#pragma omp
simd`` and gcc's loop vectoriser turns it into AVX2 code calling libmvec.  The vectoriser
was most of gcc's time on the residual kernels (benchmarks/results/bench_vector_kernels.json:
their gcc CPU time in either form).  Here the same instruction list is written on GCC's
vector type of four doubles, each statement twice: lanes ``c`` to ``c + 3`` and ``c + 4``
to ``c + 7``, two independent chains as the vectoriser's code has (with one, daeF was a
quarter slower: the long latencies of division, square root and libmvec's calls were not
overlapped).  Each SX work variable is a vector, each operation the vector operation,
each maths function the libmvec variant the vectoriser calls (``_ZGVdN4v_exp``, ...).
The values are the loop form's bit for bit: the arithmetic is IEEE lane by lane in the
same order, comparisons give 1.0 or +0.0, the selects (fmin, fmax, sign, if_else_zero)
pick the same operand, the maths functions are the same functions on the same lanes
(tests/codegen/test_vector_kernels.py, special values included).  Lanes past a block's
count are computed from its index table's padding (copies of the group's last instance)
and not stored.

Written only where that holds: with AVX2 and every maths function of the kernel in this
machine's libmvec (``vector_flags``), and not where gcc rewrites the loop form so that it
computes otherwise (a maths call with a constant operand: ``pow(x, 2.0)`` becomes ``x*x``;
sin and cos of one value: one scalar ``sincos``, which leaves the whole loop scalar); there
:class:`ltdmodel.codegen.kernels.Unsupported` keeps the loop form.  Only the residual's
kernels (read from W through the index table); the Jacobian's read a block buffer filled
for the block's count only, and gcc compiles their loop form as fast as their vector form.
"""

import casadi as ca

from ltdmodel.codegen.kernels import VECTOR_MATHS, Unsupported, c_const

#: the C before the kernels: the vector types and the few helpers the statements use
PRELUDE = r"""#include <math.h>
#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif
typedef double ltdv_d __attribute__((vector_size(32)));
typedef long long ltdv_m __attribute__((vector_size(32)));
static inline ltdv_d ltdv_load(const double* p) {
  ltdv_d r; __builtin_memcpy(&r, p, sizeof r); return r;
}
static inline ltdv_d ltdv_gather(const double* W, const int* g) {
  return (ltdv_d){W[g[0]], W[g[1]], W[g[2]], W[g[3]]};
}
static inline void ltdv_store(double* p, ltdv_d v) { __builtin_memcpy(p, &v, sizeof v); }
static inline ltdv_d ltdv_splat(double v) { return (ltdv_d){v, v, v, v}; }
/* a lane of a where m is all ones, else of b */
static inline ltdv_d ltdv_sel(ltdv_m m, ltdv_d a, ltdv_d b) {
  return (ltdv_d)(((ltdv_m)a & m) | ((ltdv_m)b & ~m));
}
/* a comparison's lanes (all ones or zero) as 1.0 or +0.0 */
static inline ltdv_d ltdv_b2d(ltdv_m m) { return (ltdv_d)(m & (ltdv_m)ltdv_splat(1.0)); }
static inline ltdv_d ltdv_abs(ltdv_d a) {
  return (ltdv_d)((ltdv_m)a & ~(ltdv_m)ltdv_splat(-0.0));
}
static inline ltdv_d ltdv_copysign(ltdv_d a, ltdv_d b) {
  ltdv_m s = (ltdv_m)ltdv_splat(-0.0);
  return (ltdv_d)(((ltdv_m)a & ~s) | ((ltdv_m)b & s));
}
"""

_BINARY = {
    ca.OP_ADD: "({a}+{b})", ca.OP_SUB: "({a}-{b})", ca.OP_MUL: "({a}*{b})",
    ca.OP_DIV: "({a}/{b})", ca.OP_POW: "_ZGVdN4vv_pow({a},{b})",
    ca.OP_CONSTPOW: "_ZGVdN4vv_pow({a},{b})",
    # the loop form's selects: (a<b || b!=b) ? a : b
    ca.OP_FMIN: "ltdv_sel(({a}<{b})|({b}!={b}),{a},{b})",
    ca.OP_FMAX: "ltdv_sel(({a}>{b})|({b}!={b}),{a},{b})",
    ca.OP_ATAN2: "_ZGVdN4vv_atan2({a},{b})", ca.OP_HYPOT: "_ZGVdN4vv_hypot({a},{b})",
    ca.OP_LT: "ltdv_b2d({a}<{b})", ca.OP_LE: "ltdv_b2d({a}<={b})",
    ca.OP_EQ: "ltdv_b2d({a}=={b})", ca.OP_NE: "ltdv_b2d({a}!={b})",
    # C's truth of a double: not equal to zero (NaN is true)
    ca.OP_AND: "ltdv_b2d(({a}!=0.)&({b}!=0.))", ca.OP_OR: "ltdv_b2d(({a}!=0.)|({b}!=0.))",
    ca.OP_IF_ELSE_ZERO: "ltdv_sel({a}!=0.,{b},ltdv_splat(0.))",
    ca.OP_COPYSIGN: "ltdv_copysign({a},{b})",
}
_UNARY = {
    ca.OP_NEG: "(-{a})", ca.OP_SQ: "({a}*{a})", ca.OP_TWICE: "(2.*{a})",
    ca.OP_INV: "(1./{a})", ca.OP_SQRT: "__builtin_ia32_sqrtpd256({a})",
    ca.OP_FABS: "ltdv_abs({a})",
    ca.OP_SIGN: "ltdv_sel({a}!={a},{a},ltdv_b2d({a}>0.)-ltdv_b2d({a}<0.))",
    ca.OP_NOT: "ltdv_b2d({a}==0.)",
    # vroundpd: toward -inf / +inf, no precision exception (as the vectorised floor, ceil)
    ca.OP_FLOOR: "__builtin_ia32_roundpd256({a},9)",
    ca.OP_CEIL: "__builtin_ia32_roundpd256({a},10)",
}
#: SX operation -> libmvec function of one argument
_MATHS = {getattr(ca, f"OP_{fn.upper()}"): fn for fn in VECTOR_MATHS
          if fn not in ("pow", "atan2", "hypot")}
#: the functions of two arguments, by the operation that calls them
_MATHS2 = {ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_ATAN2: "atan2",
           ca.OP_HYPOT: "hypot"}


def available(flags):
    """The maths functions the explicit form may call with the kernels' ``flags``
    (:func:`ltdmodel.codegen.kernels.vector_flags`): those of this machine's libmvec,
    or None without AVX2 (the loop form then)."""
    if "-mavx2" not in flags:
        return None
    return frozenset(fn for fn in VECTOR_MATHS if f"-DLTD_VM_{fn}" in flags)


def body(f, n, maths, direct=False):
    """``(declaration, statements, functions)``: the statements of ``f`` (one dense input,
    one dense output) for lanes ``c`` to ``c + 3``, its inputs read at ``x[k*n + c]`` or,
    ``direct``, at ``W[G[k*n + c]]``, its outputs written at ``y[r*n + c]``;
    ``functions``: the libmvec functions called.  Raises :class:`Unsupported` for an
    operation without an exact vector form here (a maths function not in ``maths``, a
    call, fmod)."""
    if f.n_in() != 1 or f.n_out() != 1 or not f.sparsity_in(0).is_dense() \
            or not f.sparsity_out(0).is_dense():
        raise Unsupported(f"{f.name()}: one dense input and one dense output expected")
    lines, called = [], set()
    version = {}  # work register -> how often written: (register, version) is a value
    consts, trig = set(), {}  # the values that are constants; value -> sin/cos taken of it
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        i, o = f.instruction_input(k), f.instruction_output(k)
        fn = _MATHS.get(op) or _MATHS2.get(op)
        if fn is not None:
            if fn not in maths:
                raise Unsupported(f"{f.name()}: no vector {fn} in this machine's libmvec")
            args = [(r, version.get(r, 0)) for r in (i[:2] if op in _MATHS2 else i[:1])]
            # what gcc rewrites in the loop form, which would then differ: a call with a
            # constant operand (pow(x, 2.0) becomes x*x) and sin and cos of one value
            # (one scalar sincos, which leaves the whole loop scalar)
            if any(a in consts for a in args):
                raise Unsupported(f"{f.name()}: {fn} of a constant")
            if fn in ("sin", "cos"):
                trig.setdefault(args[0], set()).add(fn)
                if len(trig[args[0]]) == 2:
                    raise Unsupported(f"{f.name()}: sin and cos of one value")
            called.add(fn)
        if op != ca.OP_OUTPUT:
            version[o[0]] = version.get(o[0], 0) + 1
            if op == ca.OP_CONST:
                consts.add((o[0], version[o[0]]))
        # each statement written for the two halves: S the variables' suffix, O the
        # lanes' offset (replaced below)
        if op == ca.OP_INPUT:
            at = f"{i[1] * n} + c@O"
            lines.append(f"w{o[0]}@S = ltdv_gather(W, G + {at});" if direct
                         else f"w{o[0]}@S = ltdv_load(x + {at});")
        elif op == ca.OP_OUTPUT:
            lines.append(f"ltdv_store(y + {o[1] * n} + c@O, w{i[0]}@S);")
        elif op == ca.OP_CONST:
            lines.append(f"w{o[0]}@S = ltdv_splat({c_const(f.instruction_constant(k))});")
        elif op in _MATHS:
            lines.append(f"w{o[0]}@S = _ZGVdN4v_{_MATHS[op]}(w{i[0]}@S);")
        elif op in _UNARY:
            lines.append(f"w{o[0]}@S = " + _UNARY[op].format(a=f"w{i[0]}@S") + ";")
        elif op in _BINARY:
            lines.append(f"w{o[0]}@S = " + _BINARY[op].format(a=f"w{i[0]}@S", b=f"w{i[1]}@S")
                         + ";")
        else:
            raise Unsupported(f"{f.name()}: SX operation {op} has no vector form here")
    # two vectors of four lanes a statement, lanes c to c + 3 and c + 4 to c + 7: two
    # independent chains of operations, as the vectoriser's code has (one chain was
    # a quarter slower, its long latencies not overlapped)
    pairs = []
    for ln in lines:
        pairs.append(ln.replace("@S", "a").replace("@O", ""))
        pairs.append(ln.replace("@S", "b").replace("@O", " + 4"))
    decl = ("ltdv_d " + ", ".join(f"w{j}a, w{j}b" for j in sorted(version)) + ";"
            if version else "")
    return decl, pairs, called


def declarations(functions):
    """The libmvec functions ``functions`` as C declarations (the AVX2 variants)."""
    out = []
    for fn in sorted(functions):
        two = fn in ("pow", "atan2", "hypot")
        out.append(f"ltdv_d _ZGVdN4{'vv' if two else 'v'}_{fn}("
                   f"{'ltdv_d, ltdv_d' if two else 'ltdv_d'});\n")
    return "".join(out)
