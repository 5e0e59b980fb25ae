"""A residual kernel written on AVX2 vectors (ltdmodel.codegen.vector_kernels) computes the
loop form's values bit for bit, special values included, and is written only where it
can: with AVX2 and the maths functions it calls in this machine's libmvec."""

import ctypes
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
from test_kernels import every_operation

from ltdmodel.codegen import fused, kernels, library, vector_kernels
from ltdmodel.codegen.fused_c import HIDDEN

FLAGS, LIBS = kernels.vector_flags() if shutil.which("gcc") else ((), ())
MATHS = vector_kernels.available(FLAGS)
pytestmark = pytest.mark.skipif(MATHS is None, reason="no gcc with AVX2 and libmvec here")


def residual_kernel(f, maths, tmp_path, name):
    """``f``'s residual kernel as the fused program writes it (``maths`` None: the loop
    form), compiled at the residual kernels' level and loaded."""
    text, _ = fused._kernel_text(f, "res", maths)
    src, so = tmp_path / f"{name}.c", tmp_path / f"{name}.so"
    # visible, to be called here (the library's kernels are hidden)
    src.write_text(text.replace("{kernel}", name).replace(HIDDEN, ""))
    subprocess.run(["gcc", *library.level_flags((*library.GROUPED_FLAGS, *FLAGS), "res"),
                    "-fPIC", "-shared", str(src), "-o", str(so), *LIBS], check=True)
    fn = getattr(ctypes.CDLL(str(so)), name)
    fn.restype = None
    return fn, text


def run(fn, f, X):
    """The kernel over one block of lanes: ``X`` (inputs, lanes) read through the index
    table of a block, as the dispatch passes it; returns (outputs, lanes)."""
    n_in, n = X.shape
    W = np.ascontiguousarray(X.ravel())
    G = np.zeros((n_in, fused.BLOCK), dtype=np.int32)
    G[:, :n] = np.arange(n_in * n).reshape(n_in, n)
    G[:, n:] = G[:, n - 1:n]  # the padding: copies of the last lane
    y = np.zeros((f.nnz_out(0), fused.BLOCK))
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int32)
    fn(W.ctypes.data_as(dp), G.ctypes.data_as(ip), y.ctypes.data_as(dp), ctypes.c_longlong(n))
    return y[:, :n]


#: what the vector form leaves to the loop form (test below): fmod, and what gcc rewrites
#: in the loop form (a constant power; sin and cos of one value)
LEFT = (ca.OP_FMOD, ca.OP_CONSTPOW, ca.OP_COS)


def vectorisable():
    """every_operation's outputs but those whose operation is one of LEFT."""
    f = every_operation()
    x = f.sx_in(0)
    out = f.call([x])[0]
    keep = [k for k in range(out.numel()) if out[k].op() not in LEFT]
    return ca.Function("vec", [x], [out[keep]])


def test_the_vector_form_is_the_loop_form_bit_for_bit(tmp_path):
    f = vectorisable()
    used = {f.instruction_id(k) for k in range(f.n_instructions())}
    assert (set(vector_kernels._UNARY) | set(vector_kernels._BINARY)) - set(LEFT) <= used
    vec, text = residual_kernel(f, MATHS, tmp_path, "vec")
    assert "ltdv_d" in text and "omp simd" not in text  # the vector form was written
    loop, _ = residual_kernel(f, None, tmp_path, "loop")
    symbols = subprocess.run(["nm", "-D", str(tmp_path / "loop.so")], capture_output=True,
                             text=True).stdout
    assert "_ZGVdN4v_exp" in symbols  # gcc vectorised the loop form: libmvec's exp
    rng = np.random.default_rng(1)
    special = [0.0, -0.0, 1.0, -1.0, np.nan, np.inf, -np.inf, 1e-310, 750.0, -750.0, 0.5, 2.0]
    for n in (4, 12, 16):  # lanes past n are computed from the padding, not stored
        X = rng.uniform(-3, 3, (3, n))
        X[:, :n] = np.where(rng.random((3, n)) < 0.4,
                            rng.choice(special, (3, n)), X[:, :n])
        a, b = run(vec, f, X), run(loop, f, X)
        assert a.tobytes() == b.tobytes()  # every bit, NaNs' and zeros' signs included


@pytest.mark.parametrize("law, why", [
    (lambda a, b: ca.exp(a) + ca.fmod(a, b), "operation"),
    (lambda a, b: ca.power(a, 3.5) + b, "pow of a constant"),
    (lambda a, b: ca.sin(a) * ca.cos(a) + b, "sin and cos of one value"),
])
def test_what_gcc_would_rewrite_keeps_the_loop_form(law, why):
    x = ca.SX.sym("x", 2)
    f = ca.Function("f", [x], [law(x[0], x[1])])
    with pytest.raises(kernels.Unsupported, match=why):
        vector_kernels.body(f, fused.BLOCK, MATHS, direct=True)
    text, _ = fused._kernel_text(f, "res", MATHS)
    assert "omp simd" in text and "ltdv_d" not in text  # the loop form instead


def test_a_maths_function_without_its_vector_variant_keeps_the_loop_form():
    x = ca.SX.sym("x", 2)
    g = ca.Function("g", [x], [ca.exp(x[0]) * x[1]])
    with pytest.raises(kernels.Unsupported, match="no vector exp"):
        vector_kernels.body(g, fused.BLOCK, MATHS - {"exp"}, direct=True)
    assert "ltdv_d" in fused._kernel_text(g, "res", MATHS)[0]
    assert "omp simd" in fused._kernel_text(g, "res", MATHS - {"exp"})[0]


def test_without_avx2_every_kernel_is_the_loop_form():
    assert vector_kernels.available(("-DLTD_VM_exp",)) is None
    assert vector_kernels.available(("-mavx2", "-DLTD_VM_exp")) == {"exp"}
