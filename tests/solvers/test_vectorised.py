"""SX Functions evaluated by numpy over many points (ltdmodel/solvers/vectorised.py): the
VM's values bit for bit, the library functions included; and the work split over forked
processes (ltdmodel/solvers/forked.py)."""

import os

import casadi as ca
import numpy as np
import pytest

from ltdmodel.solvers import vectorised
from ltdmodel.solvers.forked import in_forks
from ltdmodel.solvers.vectorised import Program


def same_bits(a, b):
    """Equal as doubles, the sign of a zero included, NaN for NaN."""
    return bool(np.all(((a == b) & (np.signbit(a) == np.signbit(b)))
                       | (np.isnan(a) & np.isnan(b))))


def vm(f, args, n):
    return np.asarray(f.map(n)(*[a if a.ndim == 1 else a for a in args]))


SPECIAL = np.array([0.0, -0.0, 1.0, -1.0, 0.5, -2.5, 1e-300, -1e300, 700.0, -745.5, 40.0,
                    np.inf, -np.inf, np.nan])


def every_op_function():
    """One SX Function of two inputs using every op the numpy form covers, the smooth laws'
    (softplus corners, tanh, sign, if_else) among them."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    outs = [x + y, x - y, x * y, x / y, ca.fmin(x, y), ca.fmax(x, y), x < y, x <= y,
            x == y, x != y, ca.logic_and(x, y), ca.logic_or(x, y), ca.copysign(x, y),
            ca.fmod(x, y), -x, ca.fabs(x), ca.sqrt(x), x * x, ca.logic_not(x),
            ca.floor(x), ca.ceil(x), ca.exp(x), ca.log(x), ca.log1p(x), ca.expm1(x),
            ca.sin(x), ca.cos(x), ca.tan(x), ca.asin(x), ca.acos(x), ca.atan(x),
            ca.sinh(x), ca.cosh(x), ca.tanh(x), ca.asinh(x), ca.acosh(x), ca.atanh(x),
            ca.erf(x), x ** y, x ** 3, ca.atan2(x, y), ca.hypot(x, y), ca.sign(x),
            ca.if_else(x > 0, y, 0), 2 * x, ca.log1p(ca.exp(-ca.fabs(x))) + ca.fmax(x, 0)]
    return ca.Function("ops", [x, y], [ca.vertcat(*outs)])


def test_every_op_gives_the_vms_values_bit_for_bit():
    f = every_op_function()
    prog = Program(f)
    assert prog.supported, prog.reason
    x = np.concatenate([SPECIAL, np.linspace(-60.0, 60.0, 2401)])
    X, Y = np.meshgrid(x, SPECIAL)
    args = [X.ravel()[None, :], Y.ravel()[None, :]]
    n = X.size
    with np.errstate(all="ignore"):
        mine = prog(args, n).copy()
    ref = vm(f, args, n)
    for k in range(ref.shape[0]):
        assert same_bits(mine[k], ref[k]), f"output {k} differs"


def test_numpys_tanh_is_not_taken_where_it_differs_from_the_c_librarys():
    """numpy's SIMD tanh differs from the C library's in the last bit at some arguments
    (AVX2): the program then computes it with math.tanh (the C library's) and still gives
    the VM's values."""
    x = np.linspace(-3.0, 3.0, 20001)
    own = np.tanh(x)
    libm = np.array([np.float64(v) for v in map(__import__("math").tanh, x.tolist())])
    assert vectorised.numpy_matches(ca.OP_TANH) == same_bits(own, libm)
    u = ca.SX.sym("u")
    f = ca.Function("t", [u], [ca.tanh(u)])
    assert same_bits(Program(f)([x[None, :]], x.size)[0], vm(f, [x[None, :]], x.size)[0])


def test_a_parameter_input_is_shared_by_every_point_and_repeats_are_merged():
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    corner = ca.log1p(ca.exp(-ca.fabs(x[0] - p)))  # built twice: the same operation
    f = ca.Function("f", [x, p], [ca.vertcat(corner * 3, ca.log1p(ca.exp(-ca.fabs(x[0] - p)))
                                             + x[1])])
    merged, plain = Program(f), Program(f, cse=False)
    exps = [s for s in merged.steps if s[1] is np.exp]
    assert len(exps) == 1 and len([s for s in plain.steps if s[1] is np.exp]) == 2
    X = np.vstack([np.linspace(-5, 5, 11), np.arange(11.0)])
    ref = vm(f, [X, np.array([0.5])], 11)
    for prog in (merged, plain):
        assert same_bits(prog([X, np.array([0.5])], 11), ref)


def test_an_instruction_without_a_numpy_form_is_named():
    u = ca.SX.sym("u")
    prog = Program(ca.Function("f", [u], [ca.erfinv(u) + 1]))
    assert not prog.supported
    assert prog.reason == "instruction 1 (erfinv) has no numpy form"


def test_in_forks_gives_the_results_in_order_and_an_error_in_its_place():
    def task(k):
        if k == 3:
            raise ValueError("task 3 failed")
        return k * k, os.getpid()

    tasks = [lambda k=k: task(k) for k in range(5)]
    for got in (in_forks(tasks, 1), in_forks(tasks, 2)):  # (forked only if it can be)
        assert [r[0] for i, r in enumerate(got) if i != 3] == [0, 1, 4, 16]
        assert isinstance(got[3], ValueError) and str(got[3]) == "task 3 failed"


FORKED = """
import os
from ltdmodel.solvers.forked import can_fork, in_forks
assert can_fork()
got = in_forks([lambda k=k: (k, os.getpid()) for k in range(4)], 2)
print([k for k, _ in got], len({pid for _, pid in got}), got[0][1] == os.getpid())
"""


def test_in_forks_runs_every_other_task_in_a_child_process():
    """In a process of its own (this one may hold other threads: then nothing forks)."""
    import subprocess
    import sys
    from pathlib import Path

    if not hasattr(os, "fork"):
        pytest.skip("no os.fork on this platform")
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", FORKED], cwd=root, capture_output=True,
                         text=True, env={**os.environ, "PYTHONPATH": str(root)}, check=True)
    assert out.stdout.split("\n")[0] == "[0, 1, 2, 3] 2 True"
