"""An SX Function evaluated by numpy over many points at once, instruction by instruction.

CasADi's virtual machine evaluates an SX Function one point (one output time) at a time,
about 10 ns an instruction: a summary's selection of 15,691 instructions over a run of
22,001 output times is 345 million of them, 2-4 s.  A
:class:`Program` runs the same algorithm (``Function.instruction_id``, ``_input``,
``_output``, ``_constant``) with each work-vector entry a numpy row over all the points of
a chunk: one numpy call per instruction and chunk, the loop over the points in numpy's C.

The values are CasADi's, bit for bit: the arithmetic (``+ - * /``, square root,
comparisons, ``fmin``/``fmax``, ``fabs``, ...) is IEEE in both, and a function of the C
library (exp, log1p, sin, tanh, pow, ...) runs in numpy's loop only where numpy gives
CasADi's own values on a test set (:func:`numpy_matches`; numpy's SIMD ``tanh`` does not on
AVX2, its AVX-512 exp and log do not either), otherwise through CasADi itself mapped over
the row.  A Function with an instruction outside these tables is not vectorised
(``Program.supported`` False, ``reason`` says which): the caller keeps the VM.
"""

import functools
import math

import casadi as ca
import numpy as np

#: exact in IEEE arithmetic: numpy's and C's results are the same bits
_BINARY = {ca.OP_ADD: np.add, ca.OP_SUB: np.subtract, ca.OP_MUL: np.multiply,
           ca.OP_DIV: np.true_divide,
           ca.OP_LT: np.less, ca.OP_LE: np.less_equal, ca.OP_EQ: np.equal,
           ca.OP_NE: np.not_equal, ca.OP_AND: np.logical_and, ca.OP_OR: np.logical_or,
           ca.OP_COPYSIGN: np.copysign, ca.OP_FMOD: np.fmod}
_UNARY = {ca.OP_NEG: np.negative, ca.OP_FABS: np.fabs, ca.OP_SQRT: np.sqrt,
          ca.OP_SQ: np.square, ca.OP_NOT: np.logical_not, ca.OP_FLOOR: np.floor,
          ca.OP_CEIL: np.ceil}
#: functions of the C library: numpy's loop where it matches CasADi's values, else CasADi
_LIBM_UNARY = {ca.OP_EXP: np.exp, ca.OP_LOG: np.log, ca.OP_LOG1P: np.log1p,
               ca.OP_EXPM1: np.expm1, ca.OP_SIN: np.sin, ca.OP_COS: np.cos,
               ca.OP_TAN: np.tan, ca.OP_ASIN: np.arcsin, ca.OP_ACOS: np.arccos,
               ca.OP_ATAN: np.arctan, ca.OP_SINH: np.sinh, ca.OP_COSH: np.cosh,
               ca.OP_TANH: np.tanh, ca.OP_ASINH: np.arcsinh, ca.OP_ACOSH: np.arccosh,
               ca.OP_ATANH: np.arctanh, ca.OP_ERF: None}
_LIBM_BINARY = {ca.OP_POW: np.power, ca.OP_CONSTPOW: np.power, ca.OP_ATAN2: np.arctan2,
                ca.OP_HYPOT: np.hypot}
#: Python's math functions of the same ops (the C library's, one value at a time): where
#: numpy's do not match, these do at about 60 ns a value, against CasADi's map at 400 ns
_MATH = {ca.OP_EXP: math.exp, ca.OP_LOG: math.log, ca.OP_LOG1P: math.log1p,
         ca.OP_EXPM1: math.expm1, ca.OP_SIN: math.sin, ca.OP_COS: math.cos,
         ca.OP_TAN: math.tan, ca.OP_ASIN: math.asin, ca.OP_ACOS: math.acos,
         ca.OP_ATAN: math.atan, ca.OP_SINH: math.sinh, ca.OP_COSH: math.cosh,
         ca.OP_TANH: math.tanh, ca.OP_ASINH: math.asinh, ca.OP_ACOSH: math.acosh,
         ca.OP_ATANH: math.atanh, ca.OP_ERF: math.erf, ca.OP_POW: math.pow,
         ca.OP_CONSTPOW: math.pow, ca.OP_ATAN2: math.atan2}
_OP_NAMES = {getattr(ca, a): a[3:].lower() for a in dir(ca) if a.startswith("OP_")}


def _test_values():
    """Arguments on which numpy's version of a library function is compared with
    CasADi's: a dense sweep of the usual range, wide magnitudes, and the special values."""
    wide = np.logspace(-300, 300, 301)
    return np.concatenate([np.linspace(-50.0, 50.0, 2001), np.linspace(-1.0, 1.0, 401),
                           wide, -wide, [0.0, -0.0, np.inf, -np.inf, np.nan, 745.2, -745.2,
                                         709.8, 1e-320]])


def _same_bits(a, b):
    return bool(np.all((a == b) & (np.signbit(a) == np.signbit(b))
                       | (np.isnan(a) & np.isnan(b))))


def _test_args(op):
    x = _test_values()
    return [x] if op in _LIBM_UNARY else [x, np.roll(x, 7919)]


@functools.cache
def numpy_matches(op):
    """Whether numpy's function for the op code ``op`` gives CasADi's values (the same
    bits, NaN for NaN) on :func:`_test_values` (binary ops: on pairs of them)."""
    ufunc = _LIBM_UNARY.get(op) or _LIBM_BINARY.get(op)
    if ufunc is None:
        return False
    args = _test_args(op)
    with np.errstate(all="ignore"):
        mine = ufunc(*args)
    return _same_bits(mine, _casadi_op(op, args[0].size)(*args))


@functools.cache
def math_matches(op):
    """Whether Python's math function of ``op`` gives CasADi's values on the test values
    where it gives any (it raises where C returns NaN or inf: :func:`_by_math` then
    leaves the row to CasADi)."""
    fn = _MATH.get(op)
    if fn is None:
        return False
    args = _test_args(op)
    ok = np.ones(args[0].size, bool)
    mine = np.empty(args[0].size)
    for k, a in enumerate(zip(*[r.tolist() for r in args])):
        try:
            mine[k] = fn(*a)
        except (ValueError, OverflowError):
            ok[k] = False
    ref = _casadi_op(op, args[0].size)(*args)
    return bool(ok.any()) and _same_bits(mine[ok], ref[ok])


@functools.lru_cache(maxsize=64)
def _casadi_op(op, n):
    """The single op ``op`` mapped by CasADi over ``n`` points: a callable of numpy rows
    returning a new row (CasADi's own values, by construction)."""
    u, v = ca.SX.sym("u"), ca.SX.sym("v")
    if op in _LIBM_UNARY:
        f = ca.Function("op", [u], [ca.SX.unary(op, u)])
    else:
        f = ca.Function("op", [u, v], [ca.SX.binary(op, u, v)])
    F = f.map(n)

    def call(*rows):
        return np.asarray(F(*[r[None, :] for r in rows])).ravel()
    return call


def _if_else_zero(c, y, out):
    """CasADi's ``if_else_zero(c, y)``: 0 where c == 0, else y (NaN where c is NaN)."""
    np.copyto(out, np.where(c == 0, 0.0, y))


def _sign(x, out):
    """CasADi's sign: -1 below 0, 1 above, x itself at 0 (signed) and NaN."""
    r = np.sign(x)
    np.copyto(r, x, where=(x == 0))
    np.copyto(out, r)


def _first_of_equals(ufunc):
    """CasADi's fmin / fmax: numpy's, but the first operand where the two compare equal
    (numpy's SIMD loops give the second: fmin(-0.0, 0.0) is -0.0 in C, 0.0 in numpy)."""
    def minmax(x, y, out):
        r = ufunc(x, y)
        np.copyto(r, x, where=(x == y))
        np.copyto(out, r)
    return minmax


def _twice(x, out):
    np.multiply(x, 2.0, out)


def _libm(op):
    """The evaluation of a library function's op: numpy's ufunc if it matches CasADi's
    values (numpy_matches), else Python's math function value by value (math_matches),
    else CasADi's map of the op over the row."""
    if numpy_matches(op):
        return _LIBM_UNARY.get(op) or _LIBM_BINARY[op]
    if math_matches(op):
        return functools.partial(_by_math, op)

    def through_casadi(*rows):
        *args, out = rows
        np.copyto(out, _casadi_op(op, out.size)(*args))
    return through_casadi


def _by_math(op, *rows):
    """The op by Python's math function, value by value; a row where it raises (a domain
    or range error, where C gives NaN or inf) by CasADi's map."""
    *args, out = rows
    fn = _MATH[op]
    try:
        out[:] = list(map(fn, *[r.tolist() for r in args]))
    except (ValueError, OverflowError):
        np.copyto(out, _casadi_op(op, out.size)(*args))


_SPECIAL = {ca.OP_IF_ELSE_ZERO: (_if_else_zero, 2), ca.OP_SIGN: (_sign, 1),
            ca.OP_TWICE: (_twice, 1), ca.OP_FMIN: (_first_of_equals(np.fmin), 2),
            ca.OP_FMAX: (_first_of_equals(np.fmax), 2)}


#: the arrays of a Program's ``code``
CODE_KEYS = ("op", "i", "o", "const", "rows", "shape")


def without_repeats(f):
    """``f`` with its repeated subexpressions computed once (``casadi.cse``: the same
    operation on the same operands, the same values): a train's outputs repeat the route's
    corner terms at each vehicle's position (the curve resistance, curvature and cant
    tables share their corners), 18 % of a 30-vehicle summary's instructions."""
    args = [ca.SX.sym(f.name_in(k), f.sparsity_in(k)) for k in range(f.n_in())]
    out = ca.cse(f.call(args))
    return ca.Function(f.name(), args, out, f.name_in(), f.name_out())


class Program:
    """The algorithm of the SX Function ``f`` (inputs: rows of values per point, or a
    vector shared by all points; one column output), its repeated subexpressions merged
    first (``cse``: :func:`without_repeats`), as numpy operations.
    ``supported``: False when ``f`` has an instruction outside the tables (``reason``
    names it); ``sz_w``: its work-vector entries (a row each during an evaluation);
    ``code``: the instructions as arrays (:meth:`from_code` makes the Program again
    without ``f``: the disk cache of ltdmodel.solvers.outputs)."""

    def __init__(self, f, cse=True):
        if cse:
            f = without_repeats(f)
        n = f.n_instructions()
        # per instruction: op code, up to two input and two output slots (-1: none), the
        # constant of a constant
        op, ins, outs, const = [], [], [], [0.0] * n
        for k in range(n):
            op.append(f.instruction_id(k))
            ins.append((*f.instruction_input(k)[:2], -1, -1)[:2])
            outs.append((*f.instruction_output(k)[:2], -1, -1)[:2])
            if op[-1] == ca.OP_CONST:
                const[k] = float(f.instruction_constant(k))
        self._compile({"op": np.array(op, np.int64), "i": np.array(ins, np.int64).reshape(n, 2),
                       "o": np.array(outs, np.int64).reshape(n, 2), "const": np.array(const),
                       "rows": np.asarray(f.sparsity_out(0).row(), np.int64),
                       "shape": np.array([f.sz_w(), f.size1_out(0)], np.int64)})

    @classmethod
    def from_code(cls, code):
        """The Program of the arrays ``code`` (another Program's :attr:`code`); a
        ValueError for arrays that cannot be one (work slots or rows out of range)."""
        code = {k: np.asarray(code[k]) for k in CODE_KEYS}
        sz_w, n_out = (int(v) for v in code["shape"])
        op, i, o, rows = code["op"], code["i"], code["o"], code["rows"]
        out, inp = op == ca.OP_OUTPUT, op == ca.OP_INPUT
        reads = i[~(out | inp | (op == ca.OP_CONST))]  # an op's operands (-1: none)
        slots = np.concatenate([o[~out, 0], i[out, 0], reads[reads >= 0]])
        if (slots.size and (slots.min() < 0 or slots.max() >= sz_w)) or (
                out.any() and (o[out, 1].min() < 0 or o[out, 1].max() >= rows.size)) or (
                rows.size and (rows.min() < 0 or rows.max() >= n_out)):
            raise ValueError("a program's code with work slots or rows out of range")
        prog = cls.__new__(cls)
        prog._compile(code)
        return prog

    def _compile(self, code):
        self.code = code
        self.sz_w, self.n_out = (int(v) for v in code["shape"])
        # the output's row of each of its non-zeros (an observable may be a structural 0)
        self.rows = code["rows"].tolist()
        self.supported, self.reason = True, ""
        self._plans = {}
        self.steps = []  # (kind, function or value, input slots, output slots)
        for k, (op, i, o, c) in enumerate(zip(code["op"].tolist(), code["i"].tolist(),
                                              code["o"].tolist(), code["const"].tolist())):
            step = self._step(op, i, o, c)
            if step is None:
                self.supported = False
                self.reason = f"instruction {k} ({_OP_NAMES.get(op, op)}) has no numpy form"
                self.steps = []
                return
            self.steps.append(step)

    @staticmethod
    def _step(op, i, o, const):
        if op == ca.OP_INPUT:
            return ("in", None, i, o)
        if op == ca.OP_OUTPUT:
            return ("out", None, i, o)
        if op == ca.OP_CONST:
            return ("const", const, i, o)
        if op in _BINARY:
            return ("op", _BINARY[op], i[:2], o)
        if op in _UNARY:
            return ("op", _UNARY[op], i[:1], o)
        if op in _SPECIAL:
            fn, n = _SPECIAL[op]
            return ("op", fn, i[:n], o)
        if op in _LIBM_UNARY:
            return ("op", _libm(op), i[:1], o)
        if op in _LIBM_BINARY:
            return ("op", _libm(op), i[:2], o)
        return None

    def _plan(self, n):
        """The calls of one evaluation over ``n`` points, bound to a work array and an
        output of their own (kept for the last two widths: a run's chunks and its last),
        with the positions of the input copies, bound per evaluation."""
        plan = self._plans.get(n)
        if plan is not None:
            return plan
        W = np.empty((self.sz_w, n))
        w = list(W)
        Y = np.zeros((self.n_out, n))  # rows of structural zeros stay 0
        calls, inputs = [], []
        for kind, fn, i, o in self.steps:
            if kind == "op":
                calls.append((fn, (*[w[j] for j in i], w[o[0]])))
            elif kind == "in":
                inputs.append((len(calls), i[0], i[1], w[o[0]]))
                calls.append(None)
            elif kind == "const":
                calls.append((w[o[0]].fill, (fn,)))
            else:
                calls.append((np.copyto, (Y[self.rows[o[1]]], w[i[0]])))
        if len(self._plans) >= 2:
            self._plans.pop(next(iter(self._plans)))
        plan = self._plans[n] = (calls, inputs, Y)
        return plan

    def release(self):
        """Free the work arrays of the evaluations (a kept Program holds none between
        them)."""
        self._plans.clear()

    def __call__(self, inputs, n):
        """The output over ``n`` points, an array (n_out, n), valid until the next call:
        ``inputs``, one per input of ``f``, each an array (its rows, n) or a vector shared
        by all the points."""
        calls, where, Y = self._plan(n)
        for k, j, r, row in where:
            src = inputs[j]
            calls[k] = (row.fill, (float(src[r]),)) if src.ndim == 1 else (
                np.copyto, (row, src[r]))
        with np.errstate(all="ignore"):  # CasADi's values: inf and NaN where C gives them
            for fn, args in calls:
                fn(*args)
        return Y
