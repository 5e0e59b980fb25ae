"""C code generation of the scaled DAE and of the Jacobian IDAS needs.

The default layout (:func:`grouped_dae_function`) generates the grouped model of
:mod:`ltdmodel.compiler.grouping`: one small C function per component template, called in a loop
over its instances by CasADi's ``map`` (``"serial"``), and the Jacobian from each
template's own sparse Jacobian mapped over its instances, chained level by level
(:meth:`ltdmodel.compiler.grouping.GroupedDAE.expressions`), never a differentiation of one
flattened graph.  The C is about 1 MB for the 212-vehicle train and gcc builds it in
seconds at ``-O2`` with
``-fno-semantic-interposition`` (which lets gcc inline CasADi's small helpers such as
``fabs`` and ``sign`` under ``-fPIC``: about -10 % residual time, identical output;
shared notes casadi-idas.md).  ``-ffast-math`` is never used: linked in one step with
``-shared`` it turns on flush-to-zero for the whole process.

With the vectorised kernels (the default), ``dae``, ``daeF`` and ``jacF`` are C functions
of the fused program (:mod:`ltdmodel.codegen.fused`: the whole residual and Jacobian in one
C function each, on one or two threads, :func:`set_threads`; no MX glue), unless a
template has no kernel; ``fused=False`` (or a sensitivity library) keeps the MX graph of
the kernels.  The fused program's kernels are compiled once per C text, flags and
compiler and kept in :data:`KERNEL_STORE` beside the libraries, each kind of file at its
level (:data:`FUSED_LEVELS`).

The flat layout (:func:`dae_function`, ``codegen={"layout": "flat"}``, kept for
comparison) generates the flattened SX of :meth:`Model.dae`.  Both rely on this:

CasADi's IDAS interface asks its DAE function (the "oracle", inputs ``t, x, z, p, u``,
outputs ``ode, alg, quad, zero``) for two derived functions through ``factory``:
``daeF`` (``ode``, ``alg``) for the residual and ``jacF`` (``jac_ode_x``,
``jac_alg_x``, ``jac_ode_z``, ``jac_alg_z``) for the Newton matrix.  An oracle that
is an ``external`` Function from a shared library hands out the library's own
functions of those names (casadi ``External::factory``), so generating exactly these
three, compiling them with the system C compiler and passing
``casadi.external("dae", lib)`` to ``casadi.integrator`` runs IDAS on compiled code
(the integrator itself cannot be code-generated, casadi#1748; JIT options on the
integrator fail in 3.8.2 while building the Jacobian).

Large SX functions compile slowly (the compiler's passes grow faster than linearly
with the size of one C function), so in the flat layout the residual and the Jacobian are
split into row blocks of at most ``chunk`` instructions, each its own C function, called
from a thin MX wrapper.  Parameters stay inputs of the generated code: changing one never
recompiles.  Libraries are cached on disk under ``$LTDMODEL_CACHE`` (default
``~/.cache/ltdmodel``), keyed by a hash of the serialized DAE, the compiler and its
flags and the CasADi version.

:func:`grouped_dae_function` returns ``(None, reason)`` and :func:`dae_function` ``None``
when no compiler is found or compilation fails; ``ltdmodel.solvers.simulate.backend`` then runs the
SX virtual machine (``model.dae()``) and logs a warning with the reason.
"""

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from ltdmodel import config
from ltdmodel.config import CHUNK, FLAGS, GROUPED_FLAGS, SENSITIVITY_FLAGS, cache_dir

#: version of the generated layout, part of the cache key
LAYOUT = 14
#: the optimisation level of each kind of C file of the fused program (its kernels'
#: residual and Jacobian files, its dispatch file), replacing GROUPED_FLAGS' -O; part of
#: the cache key.  No level or flag here changes a value (no -ffast-math, no contraction;
#: -O1 vectorises the omp simd loops as -O2 does).  The kernels at -O1: the same daeF time,
#: jacF about 1 % slower against -O2 without gcc's global CSE, for a tenth to a fifth less
#: of gcc's time on the Jacobian kernels (benchmarks/results/bench_vector_kernels.json); the
#: dispatch file (the chain program's loop) at -O1 made jacF slower
#: (benchmarks/bench_build_cold.py --runtime, its results file)
FUSED_LEVELS = (("res", "-O1"), ("jac", "-O1"), ("dispatch", "-O2"))
#: the folder of the compiled kernels (object files by their C and flags), beside the
#: libraries
KERNEL_STORE = "kernels"
#: version of the sensitivity libraries' layout, part of their cache key
SENSITIVITY_LAYOUT = 8

#: counters for tests and benchmarks: compiler invocations, cache hits, failures; ``gcc``:
#: one row per compiler run of this process (file, bytes, wall s, CPU s of the child),
#: ``c_phases``: the C phase's parts (s), ``labels``: what each fused file is, for
#: benchmarks/bench_build_cold.py; the kernels found in and put into the store
stats = {"compiles": 0, "cache_hits": 0, "failures": 0, "compile_time": 0.0,
         "kernel_compile_time": 0.0, "gcc": [], "c_phases": {}, "kernels_stored": 0,
         "kernels_found": 0, "labels": {}}


def _clock(part, t0):
    """Add the time since ``t0`` to ``stats["c_phases"][part]``; returns now."""
    now = time.perf_counter()
    stats["c_phases"][part] = stats["c_phases"].get(part, 0.0) + now - t0
    return now

_IN = ["t", "x", "z", "p", "u"]
#: the generated functions whose Jacobian sparsity the library carries
_WITH_SPARSITY = ("dae", "daeF", "quadF")
_JAC = ["jac:ode:x", "jac:alg:x", "jac:ode:z", "jac:alg:z"]


def compiler_available(compiler="gcc"):
    return shutil.which(compiler) is not None


def _oracle(dae):
    """The SX DAE as a Function with the integrator's oracle signature."""
    u = ca.SX.sym("u", 0)
    return ca.Function("dae", [dae["t"], dae["x"], dae["z"], dae["p"], u],
                       [dae["ode"], dae["alg"], ca.SX(0, 1), ca.SX(0, 1)],
                       ca.dyn_in(), ca.dyn_out())


def _blocks(f, n_rows, chunk):
    """Row ranges of f's single output so that each block has about ``chunk``
    instructions (estimated from the whole function)."""
    n = max(1, -(-f.n_instructions() // chunk))
    step = max(1, -(-n_rows // n))
    return [(a, min(a + step, n_rows)) for a in range(0, n_rows, step)]


def _split(name, syms, expr, chunk):
    """An MX Function of ``syms`` equal to the SX ``expr``, calling one SX Function per
    block of rows (each generated as its own C function)."""
    whole = ca.Function(name + "_all", syms, [expr])
    mx = [ca.MX.sym(n, s.sparsity()) for n, s in zip(_IN, syms)]
    rows = expr.size1()
    if rows == 0:
        return mx, ca.MX(expr.sparsity())
    parts = []
    for k, (a, b) in enumerate(_blocks(whole, rows, chunk)):
        g = ca.Function(f"{name}_{k}", syms, [expr[a:b, :]])
        parts.append(g(*mx))
    return mx, ca.vertcat(*parts)


def _functions(dae, chunk):
    """dae, daeF and jacF as Functions to generate (daeF and jacF in row blocks)."""
    t, x, z, p = dae["t"], dae["x"], dae["z"], dae["p"]
    u = ca.SX.sym("u", 0)
    syms = [t, x, z, p, u]
    nx = x.numel()
    res = ca.vertcat(dae["ode"], dae["alg"])
    mx, R = _split("res", syms, res, chunk)
    daeF = ca.Function("daeF", mx, [R[:nx], R[nx:]], _IN, ["ode", "alg"])
    J = ca.jacobian(res, ca.vertcat(x, z))
    mxj, JM = _split("jac", syms, J, chunk)
    jacF = ca.Function("jacF", mxj, [JM[:nx, :nx], JM[nx:, :nx], JM[:nx, nx:], JM[nx:, nx:]],
                       _IN, [s.replace(":", "_") for s in _JAC])
    o = [ca.MX.sym(n, s.sparsity()) for n, s in zip(_IN, syms)]
    ode, alg = daeF(*o)
    oracle = ca.Function("dae", o, [ode, alg, ca.MX(0, 1), ca.MX(0, 1)],
                         ca.dyn_in(), ca.dyn_out())
    return oracle, daeF, jacF


def _key(dae, compiler, flags, chunk):
    h = hashlib.sha256()
    h.update(_oracle(dae).serialize().encode())
    h.update(repr((LAYOUT, compiler, tuple(flags), chunk, ca.__version__)).encode())
    return h.hexdigest()[:24]


def dae_function(dae, *, compiler="gcc", flags=FLAGS, chunk=CHUNK, directory=None):
    """A compiled DAE for ``casadi.integrator(name, 'idas', <this>, t0, tout, opts)``.

    ``dae``: the dict of :meth:`Model.dae` (SX).  Returns ``casadi.external('dae',
    lib)`` with ``daeF`` and ``jacF`` in the library, or ``None`` if ``compiler``
    is not found or fails (the caller falls back to the SX virtual machine).
    """
    f, _ = _build(_key(dae, compiler, flags, chunk),
                  lambda tmp: (_functions(dae, chunk), [], ["-lm"]), compiler, flags, directory)
    return f


class CompileFailed(RuntimeError):
    """The C compiler failed (the message says how: its exit code and first line)."""


def _failure(compiler, proc):
    err = (proc.stderr or proc.stdout or "").strip().splitlines()
    return f"{compiler} failed (exit {proc.returncode}): " + (err[0][:200] if err else
                                                             "no output")


def _compile_parallel(compiler, flags, sources, flags_of=None, tag=""):
    """Object files of the C ``sources``, compiled as many at a time as there are CPUs,
    the largest first (so that the last run to end is a small one); ``flags_of``: a
    source's own flags instead of ``flags``.  Raises :class:`CompileFailed` with the
    compiler's message.  Each run's wall and CPU time go to ``stats["gcc"]``, its file
    name followed by ``tag``."""
    objects = [src[:-2] + ".o" for src in sources]
    pending = sorted(zip(sources, objects), key=lambda so: -os.path.getsize(so[0]))
    running = []  # (process, source, its output's file, start)
    width = max(1, os.cpu_count() or 1)
    try:
        while pending or running:
            while pending and len(running) < width:
                src, obj = pending.pop(0)
                own = (flags_of or {}).get(src, flags)
                log = open(src + ".log", "w+")  # noqa: SIM115 - closed when it ends
                # in the source's folder: the files it includes by name (.incbin) are there
                proc = subprocess.Popen([compiler, *own, "-fPIC", "-c", os.path.abspath(src),
                                         "-o", os.path.abspath(obj)],
                                        stdout=log, stderr=subprocess.STDOUT,
                                        cwd=os.path.dirname(os.path.abspath(src)))
                running.append((proc, src, log, time.perf_counter()))
            _reap(compiler, running, tag)
    finally:
        for proc, _, log, _ in running:
            proc.kill()
            proc.wait()
            log.close()
    return objects


def _reap(compiler, running, tag=""):
    """Wait until a compiler run of ``running`` ends (polled: waiting for any child would
    reap other parts' children), record it in ``stats["gcc"]`` and remove it; raises
    :class:`CompileFailed` if it failed."""
    k = 0
    while True:
        pid, status, usage = os.wait4(running[k][0].pid, os.WNOHANG)
        if pid:
            break
        k = (k + 1) % len(running)
        if not k:
            time.sleep(0.002)
    proc, src, log, t0 = running.pop(k)
    proc.returncode = os.waitstatus_to_exitcode(status)
    stats["gcc"].append((os.path.basename(src) + tag, os.path.getsize(src),
                         time.perf_counter() - t0, usage.ru_utime + usage.ru_stime))
    log.seek(0)
    out = log.read()
    log.close()
    if proc.returncode != 0:
        raise CompileFailed(_failure(compiler, subprocess.CompletedProcess(
            proc.args, proc.returncode, out, "")))


def _build(key, functions, compiler, flags, directory):
    """Compile ``functions(tmp)`` into ``ltd_<key>.so`` unless it is cached; returns
    (external 'dae' Function or None, what happened).  ``functions(tmp)`` returns the
    Functions to generate, object files to link in and the libraries to link
    (``tmp``: a scratch directory for those objects)."""
    if not compiler_available(compiler):
        stats["failures"] += 1
        return None, f"no C compiler '{compiler}' found"
    directory = Path(directory) if directory else cache_dir()
    lib = directory / f"ltd_{key}.so"
    if lib.exists():
        try:
            f = ca.external("dae", str(lib))
            stats["cache_hits"] += 1
            return f, f"cached library {lib}"
        except RuntimeError:
            lib.unlink(missing_ok=True)  # stale or broken: rebuild
    tb = time.perf_counter()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=directory) as tmp:
            fs, objects, libs = functions(tmp)
            stats["compiles"] += 1
            if fs is None:  # the library is made: objects[0] (the fused program's)
                os.replace(objects[0], lib)  # atomic: concurrent runs never load a part
            else:
                failed = _glue(key, fs, objects, libs, compiler, flags, tmp, lib)
                if failed:
                    stats["failures"] += 1
                    return None, failed
    except CompileFailed as err:
        stats["failures"] += 1
        return None, str(err)
    except (OSError, RuntimeError) as err:
        stats["failures"] += 1
        return None, f"code generation failed: {str(err).splitlines()[-1][:200]}"
    finally:
        stats["compile_time"] += time.perf_counter() - tb
    t0 = time.perf_counter()
    f = ca.external("dae", str(lib))
    _clock("load", t0)
    return f, f"compiled {lib} in {time.perf_counter() - tb:.2f} s"


def _glue(key, fs, objects, libs, compiler, flags, tmp, lib):
    """Generate the Functions ``fs`` as C, compile them and link them with ``objects``
    into ``lib``; None, or what failed."""
    t0 = time.perf_counter()
    # one C file for the Functions, and one of its own for each list among them (large
    # ones, compiled in parallel)
    files = [[f for f in fs if not isinstance(f, list)]]
    files += [f for f in fs if isinstance(f, list)]
    sources = []
    for i, group in enumerate(files):
        cg = ca.CodeGenerator(f"ltd_{key}_{i}.c", {"with_header": False})
        for f in group:
            # the Jacobian sparsity of the oracle and of the functions the integrator
            # takes from it goes into the library, or CasADi takes an external's as
            # dense: without daeF's, building the integrator of the 848-vehicle train took
            # 3.5 s (a dense 3,391 x 8,517 pattern)
            cg.add(f, f.name() in _WITH_SPARSITY)
        sources.append(cg.generate(tmp + os.sep))
    out = Path(tmp) / lib.name
    t0 = _clock("glue C", t0)
    objects = _compile_parallel(compiler, flags, sources) + list(objects)
    t0 = _clock("glue gcc", t0)
    proc = subprocess.run([compiler, "-shared", *objects, "-o", str(out), *libs],
                          capture_output=True, text=True)
    _clock("link", t0)
    if proc.returncode != 0 or not out.exists():
        return _failure(compiler, proc)
    os.replace(out, lib)  # atomic: concurrent runs never load a partial file
    return None


def _grouped_functions(model, kernel=None, chain=None):
    """dae, daeF and jacF of the grouped model, scaled as :meth:`Model.dae`; jacF from
    the templates' own Jacobians (ltdmodel.compiler.grouping.GroupedDAE.expressions; ``kernel``
    and ``chain``: see there; ``chain`` returns the four blocks of jacF, scaled)."""
    g = model.grouped
    nom = model.state_nominal
    t, x, z, p, u = (ca.MX.sym(n, s) for n, s in
                     zip(_IN, (1, model.nx, model.nz, model.np, 0)))
    ode, alg, J = g.expressions(x * ca.DM(nom), z, p, t, jacobian=True, x_scale=nom,
                                kernel=kernel, chain=chain)
    if chain:  # jacF's outputs come with its Jacobian values; daeF has its own graph
        ode, alg = g.expressions(x * ca.DM(nom), z, p, t, kernel=kernel)
    inv = ca.DM(1.0 / nom)
    ode = ode * inv
    nx = model.nx
    daeF = ca.Function("daeF", [t, x, z, p, u], [ode, alg], _IN, ["ode", "alg"])
    if chain:
        blocks = J
    else:
        Jo = ca.mtimes(ca.diag(inv), J[:nx, :]) if nx else J[:nx, :]
        blocks = [Jo[:, :nx], J[nx:, :nx], Jo[:, nx:], J[nx:, nx:]]
    jacF = ca.Function("jacF", [t, x, z, p, u], blocks, _IN,
                       [s.replace(":", "_") for s in _JAC])
    o = [ca.MX.sym(n, daeF.sparsity_in(k)) for k, n in enumerate(_IN)]
    ode, alg = daeF(*o)
    dae = ca.Function("dae", o, [ode, alg, ca.MX(0, 1), ca.MX(0, 1)], ca.dyn_in(),
                      ca.dyn_out())
    return dae, daeF, jacF


def _kernel_functions(model, key, compiler, flags, tmp, derivatives=None, fused=False):
    """The grouped functions with every template it can write evaluated by a vectorised
    kernel (:mod:`ltdmodel.codegen.kernels`), the kernels compiled into an object file of
    ``tmp``: returns (Functions, [object file], link libraries).  ``derivatives``: "fwd1"
    or "adj1", the residual's kernels also with that directional derivative (for
    sensitivities, :func:`ltdmodel.codegen.kernels.derivative_kernels`).  ``fused``: daeF
    and jacF as thin wrappers of the fused program (:mod:`ltdmodel.codegen.fused`) when
    every template has a kernel."""
    from ltdmodel.codegen import kernels

    vec_flags, libs = kernels.vector_flags(compiler)
    t0 = time.perf_counter()
    program = _program(model)
    t0 = _clock("chain program", t0)
    if fused and not derivatives:
        from ltdmodel.codegen import fused as fusedmod

        try:
            fp = fused_program(model, compiler, key, program)
            _clock("kernels C", t0)
            return _fused_library(compiler, (*flags, *vec_flags), libs, tmp, fp)
        except fusedmod.NotFused:
            pass  # a template without a kernel: the MX graph of the kernels below
    # what the kernels evaluate: every template in daeF; in jacF the templates with a
    # derivative as outputs and Jacobian values together (GroupedDAE.expressions)
    found = {}  # (group name, kind) -> (f, lanes, C name, uniform inputs)
    for gi, g in enumerate(model.grouped.groups):
        var = program.var[gi]
        for kind, f in (("res", g.template),
                        ("valjac", g.value_and_jacobian(var) if var else None)):
            if f is None or not g.n_in:
                continue
            try:
                kernels.body(f, g.n)  # raises Unsupported for calls and unknown operations
            except kernels.Unsupported:
                continue
            # inputs gathered from the same position for every instance: loop invariants
            uniform = [r for r in range(g.n_in) if np.all(g.gather[r] == g.gather[r, 0])]
            found[(g.name, kind)] = (f, kernels.lanes(g.n), f"ltd{key}_{g.name}_{kind}",
                                     uniform)
    chain_name = f"ltd{key}_chain"
    with_derivatives = {v[2] for (_, kind), v in found.items() if kind == "res"}
    # one C file per template (its kernels) and one of the chain program, compiled in
    # parallel: as one file, gcc took ~3/4 of a cold build's C phase (the same code and
    # flags either way)
    texts = {}
    for (group, _), item in found.items():
        texts.setdefault(group, []).append(item)
    sources = []
    for i, items in enumerate(list(texts.values()) + [None]):
        src = Path(tmp) / f"kernels_{i}.c"
        src.write_text(kernels.source(items, with_derivatives,
                                      (derivatives,) if derivatives else ())
                       if items is not None else
                       kernels.PRELUDE + kernels.chain_source(program, chain_name))
        sources.append(str(src))
    so = Path(tmp) / "kernels.so"
    tk = time.perf_counter()
    objects = _compile_parallel(compiler, (*flags, *vec_flags), sources)
    proc = subprocess.run([compiler, "-shared", *objects, "-o", str(so), *libs],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise CompileFailed(_failure(compiler, proc))
    stats["kernel_compile_time"] += time.perf_counter() - tk  # of compile_time (benchmarks)
    ext = {k: ca.external(name, str(so)) for k, (_, _, name, _) in found.items()}
    chain = ca.external(chain_name, str(so))
    fs = _grouped_functions(model, kernel=lambda g, kind, f: ext.get((g.name, kind)),
                            chain=lambda values: chain(values))
    return fs, objects, libs


def fused_program(model, compiler="gcc", key=None, program=None, vector_flags=None):
    """The fused program (:class:`ltdmodel.codegen.fused.Program`) of ``model`` as its
    library is built: named by its :func:`grouped_key` (``key``), on its Jacobian program
    (``program``), its residual kernels on vectors where this machine's kernel flags
    (``vector_flags``: :func:`ltdmodel.codegen.kernels.vector_flags`'s) allow
    (:func:`ltdmodel.codegen.vector_kernels.available`)."""
    from ltdmodel.codegen import fused, kernels, vector_kernels

    key = key or grouped_key(model, compiler)
    program = program if program is not None else _program(model)
    if vector_flags is None:
        vector_flags, _ = kernels.vector_flags(compiler)
    return fused.program(model, program, f"ltd{key}",
                         maths=vector_kernels.available(vector_flags))


def level_flags(flags, kind):
    """``flags`` with the optimisation level of :data:`FUSED_LEVELS` for a fused program's
    file of ``kind``."""
    level = dict(FUSED_LEVELS)[kind].split()  # "-O2" or "-O2 -fno-gcse": a level, flags
    return (*level, *(f for f in flags if not f.startswith("-O")))


def stored_kernel(store, fname, text, flags, compiler):
    """The file in the store of compiled kernels (``store``) of the kernel ``fname`` of C
    ``text`` compiled with ``flags`` by ``compiler``: named by a hash of the three."""
    from ltdmodel.codegen.kernels import compiler_identity

    h = hashlib.sha256(repr((text, flags, compiler_identity(compiler))).encode())
    return Path(store) / f"{fname[:-2]}_{h.hexdigest()[:16]}.o"


def _fused_objects(compiler, flags, fp, tmp):
    """The object files of the fused program ``fp``: each kernel's from the store of
    compiled kernels (:data:`KERNEL_STORE` beside the libraries, by a hash of its C, the
    compiler and the flags) when it is there, else compiled with the dispatch file (in
    parallel) and put there; a kernel being compiled ahead (:mod:`ltdmodel.codegen.ahead`)
    is waited for once the others are compiled.  The dispatch file, which has the train's
    tables, is always compiled."""
    from ltdmodel.codegen import ahead

    store = Path(tmp).parent / KERNEL_STORE
    objects, sources, flags_of, keep, later = [], [], {}, {}, []
    stats["labels"].update(fp.labels)
    for fname, data in fp.data.items():  # the dispatch file's tables (its .incbin)
        (Path(tmp) / fname).write_bytes(data)
    for fname, text in fp.files.items():
        kind = fp.kinds[fname]
        own = level_flags(flags, kind)
        src = str(Path(tmp) / fname)
        if kind != "dispatch":
            stored = stored_kernel(store, fname, text, own, compiler)
            running = ahead.claim(stored)
            if running is not None:  # compiled ahead right now: taken when it is done
                later.append((running, stored, src, text, own))
                continue
            if stored.exists():
                objects.append(str(stored))
                stats["kernels_found"] += 1
                continue
            keep[src[:-2] + ".o"] = stored
        Path(src).write_text(text)
        sources.append(src)
        flags_of[src] = own
    objects += store_compiled(compiler, flags, sources, flags_of, keep, store)
    sources = []
    for done, stored, src, text, own in later:
        done.wait()
        if stored.exists():
            objects.append(str(stored))
            stats["kernels_found"] += 1
        else:  # it failed ahead: compiled here, where its error is reported
            keep[src[:-2] + ".o"] = stored
            Path(src).write_text(text)
            sources.append(src)
            flags_of[src] = own
    return objects + store_compiled(compiler, flags, sources, flags_of, keep, store)


def store_compiled(compiler, flags, sources, flags_of, keep, store, tag=""):
    """The objects of ``sources`` compiled in parallel (:func:`_compile_parallel`), those
    in ``keep`` (object -> stored kernel) moved into the store of compiled kernels
    ``store``."""
    objects = []
    for obj in _compile_parallel(compiler, flags, sources, flags_of, tag) if sources else ():
        if obj in keep:
            try:
                store.mkdir(exist_ok=True)
                os.replace(obj, keep[obj])  # atomic: a concurrent build reads all or nothing
                obj = str(keep[obj])
                stats["kernels_stored"] += 1
            except OSError:
                pass  # a read-only cache: linked from the scratch folder
        objects.append(obj)
    return objects


def _fused_library(compiler, flags, libs, tmp, fp):
    """The library of the fused program ``fp`` (a :class:`ltdmodel.codegen.fused.Program`,
    with dae, daeF and jacF of its own), its C files compiled in parallel (the kernels
    found in the store of compiled kernels taken from there) and linked in ``tmp``:
    returns (None, [the library], []) (:func:`_build`: no Functions to generate)."""
    libs = (*libs, "-lpthread", "-ldl")
    tk = time.perf_counter()
    store = Path(tmp).parent / KERNEL_STORE
    for attempt in (0, 1):
        t0 = time.perf_counter()
        objects = _fused_objects(compiler, flags, fp, tmp)
        t0 = _clock("kernels gcc", t0)
        so = Path(tmp) / "fused.so"
        proc = subprocess.run([compiler, "-shared", *objects, "-o", str(so), *libs],
                              capture_output=True, text=True)
        _clock("kernels link", t0)
        if proc.returncode == 0:
            break
        stored = [o for o in objects if Path(o).parent == store]
        if attempt or not stored:
            raise CompileFailed(_failure(compiler, proc))
        for o in stored:  # a damaged stored kernel: compiled again, once
            Path(o).unlink(missing_ok=True)
    stats["kernel_compile_time"] += time.perf_counter() - tk
    return None, [str(so)], []


def _program(model):
    """The Jacobian program of the scaled grouped DAE (ode rows divided by the states'
    nominal values, as :meth:`Model.dae`)."""
    nom = model.state_nominal
    return model.grouped.jacobian_program(nom, np.concatenate([1.0 / nom, np.ones(model.nz)]))


def grouped_dae_function(model, *, compiler="gcc", flags=GROUPED_FLAGS, directory=None,
                         kernels=True, fused=True):
    """The compiled grouped DAE of ``model`` for ``casadi.integrator``, cached on disk
    (:func:`grouped_key`).  ``kernels``: evaluate the templates with the vectorised loops
    of :mod:`ltdmodel.codegen.kernels` (False: CasADi's ``map``); ``fused``: daeF and
    jacF as the fused program of :mod:`ltdmodel.codegen.fused` (False: the MX graph of
    the kernels).  Returns (Function or None, reason)."""
    if not compiler_available(compiler):
        stats["failures"] += 1
        return None, f"no C compiler '{compiler}' found"
    key = grouped_key(model, compiler, flags, kernels, fused)
    if kernels:
        from ltdmodel.codegen.kernels import describe

        f, why = _build(key, lambda tmp: _kernel_functions(model, key, compiler, flags, tmp,
                                                           fused=fused),
                        compiler, flags, directory)
        if f is None:
            return f, why
        fused = configure_threads(library_path(key, directory), key)
        return f, why + "; " + describe(compiler) + ("; fused program" if fused else "")
    return _build(key, lambda tmp: (_grouped_functions(model), [], ["-lm"]), compiler, flags,
                  directory)


def _in_scaled_parameters(model, daeF, jacF, quad, pnom, n_extra):
    """dae, daeF and jacF of the integrator that :mod:`ltdmodel.solvers.sensitivity` builds: its
    parameter input ``P = [p / pnom; extras]`` (the model's parameters divided by their
    nominal values, then the outputs' own constants) and the quadratures
    ``quad(xs, z, P, t)`` (an SX Function, or None) as the oracle's ``quad`` output."""
    t, x, z, P, u = (ca.MX.sym(n, s) for n, s in
                     zip(_IN, (1, model.nx, model.nz, model.np + n_extra, 0)))
    p = P[:model.np] * ca.DM(pnom)
    ode, alg = daeF(t, x, z, p, u)
    q = quad(x, z, P, t) if quad is not None else ca.MX(0, 1)
    dae = ca.Function("dae", [t, x, z, P, u], [ode, alg, q, ca.MX(0, 1)], ca.dyn_in(),
                      ca.dyn_out())
    dF = ca.Function("daeF", [t, x, z, P, u], [ode, alg], _IN, ["ode", "alg"])
    jF = ca.Function("jacF", [t, x, z, P, u], jacF(t, x, z, p, u), _IN,
                     [s.replace(":", "_") for s in _JAC])
    return dae, dF, jF


def sensitivity_dae_function(model, quad, pnom, n_extra, method, *, compiler="gcc",
                             flags=SENSITIVITY_FLAGS, directory=None):
    """The compiled oracle of a sensitivity integrator (:func:`_in_scaled_parameters`):
    the residual and its Jacobian from the vectorised kernels, as for a simulation, the
    quadratures as ``quadF``, and the derivatives IDAS asks for (measured: ``fwd1_daeF``
    and ``fwd1_quadF`` for forward sensitivities, ``adj1_dae`` for adjoints; CasADi's
    names of an external's directional derivatives), which CasADi's AD of the grouped MX
    graph generates as calls of the kernels' own derivative kernels
    (:func:`ltdmodel.codegen.kernels.derivative_kernels`).  ``method``: "forward" or "adjoint".
    Cached on disk like the simulation's library, keyed also by the quadratures, the
    parameters' nominal values and the method.  Returns (Function or None, reason)."""
    if not compiler_available(compiler):
        stats["failures"] += 1
        return None, f"no C compiler '{compiler}' found"
    h = hashlib.sha256(grouped_key(model, compiler).encode())
    h.update(repr(tuple(flags)).encode())
    h.update(np.asarray(pnom, dtype=float).tobytes())
    h.update(repr(("sensitivity", SENSITIVITY_LAYOUT, n_extra, method)).encode())
    if quad is not None:
        h.update(quad.serialize().encode())
    key = h.hexdigest()[:24]

    def functions(tmp):
        (_, daeF, jacF), objects, libs = _kernel_functions(
            model, key, compiler, GROUPED_FLAGS, tmp,
            derivatives="fwd1" if method == "forward" else "adj1")
        dae, dF, jF = _in_scaled_parameters(model, daeF, jacF, quad, pnom, n_extra)
        fs = [dae, dF, jF]
        if quad is not None:  # IDAS's quadF, without the residual
            t, x, z, P, u = dae.mx_in()  # a call of ``quad``: generated once
            fs.append(ca.Function("quadF", [t, x, z, P, u], [quad(x, z, P, t)], _IN,
                                  ["quad"]))
        if method == "forward":  # what IDAS asks the library for (measured)
            derivatives = [dF.forward(1)] + ([fs[-1].forward(1)] if quad is not None else [])
        else:
            derivatives = [dae.reverse(1)]
        return fs + [[d] for d in derivatives], objects, libs

    from ltdmodel.codegen.kernels import describe

    f, why = _build(key, functions, compiler, flags, directory)
    return f, (why + "; " + describe(compiler) if f is not None else why)


def grouped_key(model, compiler="gcc", flags=GROUPED_FLAGS, kernels=True, fused=True):
    """The cache key of the grouped library of ``model`` (cached on the model): a hash of
    what the library is built from, the grouped DAE (:func:`grouped_fingerprint`: each
    template's serialisation and its index maps, the constants), the states' nominal
    values, the layout version, the compiler, its flags and CasADi's version (and, for
    the MX path of the kernels, ``fused`` False).  It runs the group-by-type pass, which
    a cold build needs anyway, and costs per template, not per instance (serialising the
    flat residual of 212 vehicles took 0.18 s, 14 MB).  A model without a grouped DAE is
    keyed by its serialised flat residual.  The number of threads is not in it
    (:func:`set_threads`)."""
    def key():
        h = hashlib.sha256()
        grouped = model.grouped
        if grouped is None:
            h.update(model.residual_function().serialize().encode())
        else:
            h.update(grouped_fingerprint(grouped))
        h.update(model.state_nominal.tobytes())
        if kernels:
            from ltdmodel.codegen.kernels import vector_flags
            h.update(repr(("kernels", vector_flags(compiler))).encode())
        h.update(repr(("grouped", LAYOUT, compiler, tuple(flags), ca.__version__)).encode())
        if kernels and not fused:
            h.update(b"mx path")
        elif kernels:
            from ltdmodel.codegen.fused import source_version
            h.update(source_version().encode())
            h.update(repr(FUSED_LEVELS).encode())
        return h.hexdigest()[:24]

    return model.function(_key_memo(compiler, flags, kernels, fused), key)


def grouped_fingerprint(grouped):
    """The digest (bytes) of everything the compiled library reads of a GroupedDAE
    (ltdmodel.compiler.grouping): the sizes, each group's template (its serialisation:
    the operations and constants of one instance), its index map into the work vector
    (``gather``), output base and level, the levels, the ode and alg indices and the
    lifted constants.  Not the instances' names: a renamed component is the same library."""
    h = hashlib.sha256(repr((grouped.nx, grouped.nz, grouped.np, grouped.n_work,
                             grouped.levels)).encode())
    for g in grouped.groups:
        h.update(repr((g.name, g.base, g.level, g.gather.shape, g.gather.dtype.str)).encode())
        h.update(g.template.serialize().encode())
        h.update(g.gather.tobytes())
    for a in (grouped.ode_index, grouped.alg_index, grouped.constants):
        a = np.ascontiguousarray(a)
        h.update(repr((a.shape, a.dtype.str)).encode())
        h.update(a.tobytes())
    return h.digest()


def _key_memo(compiler, flags, kernels, fused=True):
    """Under what the model keeps its :func:`grouped_key`."""
    return (("codegen-key", compiler, tuple(flags), kernels)
            + ((FUSED_LEVELS,) if fused and kernels else ())
            + (() if fused or not kernels else ("mx",)))


def restore_key(model, key, compiler="gcc", flags=GROUPED_FLAGS, kernels=True):
    """Give ``model`` its :func:`grouped_key` without computing it (a model restored from
    the model cache, ltdmodel.codegen.model_cache, whose key was saved with it)."""
    model.function(_key_memo(compiler, flags, kernels), lambda: key)


def library_path(key, directory=None):
    """The file of the grouped library of cache key ``key``."""
    return (Path(directory) if directory else cache_dir()) / f"ltd_{key}.so"


def grouped_library_functions(model, compiler="gcc", flags=GROUPED_FLAGS, directory=None,
                              kernels=True, fused=True):
    """``(daeF, jacF)`` of the compiled grouped library of ``model`` (built if needed), the
    scaled residual and its Jacobian blocks as external Functions (for benchmarks and for
    other solvers, such as scipy's, on the same kernels)."""
    f, why = grouped_dae_function(model, compiler=compiler, flags=flags, directory=directory,
                                  kernels=kernels, fused=fused)
    if f is None:
        raise RuntimeError(f"no compiled library for model '{model.name}': {why}")
    directory = Path(directory) if directory else cache_dir()
    lib = str(directory / f"ltd_{grouped_key(model, compiler, flags, kernels, fused)}.so")
    return ca.external("daeF", lib), ca.external("jacF", lib)


#: the fused libraries loaded in this process: path -> their thread setter (ctypes)
_FUSED = {}
#: the number of threads set by :func:`set_threads` (None: ``config.threads()``)
_THREADS = [None]


def threads():
    """The number of threads the fused libraries run on: :func:`set_threads`'s, else
    ``LTDMODEL_THREADS`` (:func:`ltdmodel.config.threads`)."""
    return _THREADS[0] if _THREADS[0] is not None else config.threads()


def set_threads(n):
    """Run the fused residual and Jacobian of every library of this process on ``n``
    threads (1 or 2; None: back to ``LTDMODEL_THREADS``), from the next call on."""
    _THREADS[0] = None if n is None else max(1, int(n))
    for setter in _FUSED.values():
        setter(min(threads(), 2), config.THREAD_SPIN_US)


def configure_threads(lib, key):
    """Give the fused library ``lib`` (of cache key ``key``) the number of threads of
    :func:`threads`; returns it, or 0 if ``lib`` has no fused program."""
    import ctypes

    lib = str(lib)
    if lib not in _FUSED:
        try:
            setter = getattr(ctypes.CDLL(lib), f"ltd{key}_set_threads")
        except (OSError, AttributeError):
            return 0
        setter.argtypes = [ctypes.c_int, ctypes.c_int]
        setter.restype = None
        _FUSED[lib] = setter  # the handle keeps the library loaded
    n = min(threads(), 2)
    _FUSED[lib](n, config.THREAD_SPIN_US)
    return n


def model_dae_function(model, **kw):
    """:func:`dae_function` of ``model.dae()``, cached on the model (so changing
    parameters never recompiles); ``None`` if no compiler is available."""
    key = ("codegen", tuple(sorted((k, tuple(v) if isinstance(v, list) else v)
                                   for k, v in kw.items())))
    return model.function(key, lambda: dae_function(model.dae(), **kw))
