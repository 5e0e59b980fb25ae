"""Named quantities of a run computed on demand from its states, in chunks of time.

A :class:`~ltdmodel.solvers.result.Result` keeps the states, the algebraic variables and
the parameter vector of a run, nothing else.  An observable (a coupler force, a power,
an output of a component) is computed when asked for, and only the names asked for:

* a state or an algebraic unknown is a row of the stored trajectory (no evaluation);
* a parameter is its value in the run;
* anything else is evaluated by the model's selection function of just those names
  (:meth:`ltdmodel.compiler.model.Model.selection_function`, an SX Function whose
  instructions are only those the names need).

The selection runs as numpy operations over many output times at once
(:class:`ltdmodel.solvers.vectorised.Program`: one numpy call per instruction and chunk,
CasADi's values bit for bit), in chunks of as many times as ``OUTPUT_CHUNK_BYTES``
(ltdmodel.config) holds of its work rows, its expressions and the names: memory is
bounded whatever the length of the run, and a summary's selection over 22,001 times is
two or three chunks.  The first few times of each evaluation are checked against
CasADi's virtual machine; a Function the numpy form does not cover (an instruction
outside its tables) or that does not match runs in the VM as before: mapped over
``OUTPUT_CHUNK`` times, through a FunctionBuffer whose inputs and output are numpy arrays,
``OUTPUT_THREADS`` chunks at once in worker threads (CasADi's evaluation releases the GIL).

:meth:`Selection.chunks` hands the values over chunk by chunk (``Result.to_csv`` writes
them so), and :meth:`Selection.evaluate` gathers them into one array of the names over
the times, and :meth:`Selection.reduce` hands them to a reduction (a summary's maxima and
first crossings) without keeping them.
"""

import contextlib
import functools
import hashlib
import io
import os
import threading
import zipfile
from collections import OrderedDict, deque
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np

from ltdmodel.config import (
    OUTPUT_CHUNK,
    OUTPUT_CHUNK_BYTES,
    OUTPUT_FUNCTIONS,
    OUTPUT_NUMPY_MIN_TIMES,
    OUTPUT_PROGRAM_ENTRIES,
    OUTPUT_THREADS,
    OUTPUT_VERIFY_TIMES,
    program_cache_dir,
    program_cache_enabled,
)
from ltdmodel.files import evict_least_recent, write_atomic
from ltdmodel.solvers.forked import default_workers, in_forks
from ltdmodel.solvers.vectorised import Program

#: numpy programs of recent selection functions: (id(model), names) -> (Function, Program)
_PROGRAMS = OrderedDict()


def program(model, expressions):
    """The :class:`Program` of ``model.selection_function(expressions)``, kept for the last
    OUTPUT_FUNCTIONS selections (a sweep's repeated summaries build each once) and on
    disk (:func:`cached_program`: the next run of the same model loads it)."""
    f = model.selection_function(expressions)
    key = (id(model), tuple(expressions))
    hit = _PROGRAMS.get(key)
    if hit is not None and hit[0] is f:
        _PROGRAMS.move_to_end(key)
        return hit[1]
    prog = _PROGRAMS[key] = (f, cached_program(f) if program_cache_enabled() else Program(f))
    while len(_PROGRAMS) > OUTPUT_FUNCTIONS:
        _PROGRAMS.popitem(last=False)
    return prog[1]


#: the layout of a program's file (part of its key: a new layout never reads an old file)
PROGRAM_FORMAT = 1


def program_path(f, folder=None):
    """The file of ``f``'s Program in ``folder`` (default ``config.program_cache_dir()``):
    named by a hash of ``f``'s serialization (its every instruction, constant and name),
    CasADi's version and PROGRAM_FORMAT."""
    digest = hashlib.sha256(f.serialize().encode())
    digest.update(f"casadi {ca.__version__} format {PROGRAM_FORMAT}".encode())
    return Path(folder or program_cache_dir()) / f"{digest.hexdigest()[:32]}.npz"


def cached_program(f, folder=None):
    """``Program(f)``, its code loaded from :func:`program_path` if a run made it before,
    else built and saved there (the OUTPUT_PROGRAM_ENTRIES most recently used are kept).
    A file that does not read is built again; a cache that cannot be written is left
    alone.  A loaded program is checked like a built one: each evaluation's first times
    against the VM (:meth:`Selection._matches_vm`)."""
    path = program_path(f, folder)
    try:
        with np.load(path) as saved:
            prog = Program.from_code(saved)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        pass  # none yet, or unreadable: built again below
    else:
        with contextlib.suppress(OSError):  # evicted meanwhile by another run
            os.utime(path)  # recently used: kept by the eviction
        return prog
    prog = Program(f)
    if prog.supported:
        try:
            _save_code(path, prog.code)
            evict_least_recent(path.parent, "*.npz", OUTPUT_PROGRAM_ENTRIES)
        except OSError:
            pass  # a read-only cache: the program is built again next time
    return prog


def _save_code(path, code):
    """Write the program's arrays ``code`` to ``path`` as an .npz, atomically."""
    buf = io.BytesIO()
    np.savez(buf, **code)
    write_atomic(path, buf.getvalue())


class Selection:
    """The named quantities ``names`` of ``model`` over chunks of ``chunk`` output times
    (default: as many as OUTPUT_CHUNK_BYTES holds in numpy, OUTPUT_CHUNK in the VM);
    ``known``: name -> its values over all the times, already computed (copied, not
    evaluated); ``threads``: VM chunks evaluated at once (default ``OUTPUT_THREADS``), each
    in a thread with buffers of its own; ``backend``: "numpy" or "VM" to use that path
    (comparisons, tests), None to choose (:meth:`_prepare`: numpy for an evaluation of at
    least OUTPUT_NUMPY_MIN_TIMES times, whose program pays for its building).
    ``calls`` counts the evaluations (one per chunk with an expression to evaluate);
    ``backend`` says which path evaluated ("numpy" or "VM", None before any) and
    ``backend_reason`` why the VM."""

    def __init__(self, model, names, chunk=None, known=None, threads=None, backend=None):
        self.model = model
        self.threads = max(1, int(threads or OUTPUT_THREADS))
        known = known or {}
        self.names = list(names)
        if chunk is not None and int(chunk) < 1:
            raise ValueError(f"output chunk must be at least 1 time, got {chunk}")
        self._chunk = None if chunk is None else int(chunk)
        states = model._sindex
        algs = {n: j for j, n in enumerate(model.alg_names)}
        params = set(model.parameter_names)
        # per name: (kind, index): "x", "z", "p", "e" (an expression) or "k" (known values)
        self.rows = []
        expressions = []
        for n in self.names:
            if n in known:
                self.rows.append(("k", known[n]))
            elif n in states:
                self.rows.append(("x", states[n]))
            elif n in algs:
                self.rows.append(("z", algs[n]))
            elif n in params and n not in model._oindex:
                self.rows.append(("p", model.parameter_index(n)))
            else:
                model.observable_index(n)  # raises with suggestions for an unknown name
                self.rows.append(("e", len(expressions)))
                expressions.append(n)
        self.expressions = expressions
        self.calls = 0
        self.backend, self.backend_reason = None, ""
        self._lock = threading.Lock()
        self._program = None  # built when first evaluated (:meth:`_prepare`)
        if backend not in (None, "numpy", "VM"):
            raise ValueError(f"backend must be 'numpy', 'VM' or None, got {backend!r}")
        self._asked = backend
        if backend == "VM":
            self._use_vm("asked for (backend='VM')")

    def _prepare(self, times=None):
        """The numpy program of the expressions, once, for an evaluation of ``times``
        output times (None: any); the VM if the program has no numpy form, or for fewer
        than OUTPUT_NUMPY_MIN_TIMES times unless numpy was asked for (building the program
        costs about 30 us an instruction, the VM saves it after ~4,000 times)."""
        if not self.expressions or self._program is not None or self.backend is not None:
            return
        if self._asked is None and times is not None and times < OUTPUT_NUMPY_MIN_TIMES:
            self._use_vm(f"{times} output times, fewer than OUTPUT_NUMPY_MIN_TIMES "
                         f"({OUTPUT_NUMPY_MIN_TIMES}): the VM costs less than building "
                         "the numpy program")
            return
        self._program = program(self.model, self.expressions)
        if not self._program.supported:
            self._use_vm(self._program.reason)

    @property
    def chunk(self):
        """Output times per evaluation (see the class)."""
        if self._chunk is not None:
            return self._chunk
        if self.backend == "VM":
            return OUTPUT_CHUNK
        rows = len(self.names)  # rows copied from the trajectory or known values only
        if self.expressions:
            self._prepare()
            if self.backend == "VM":
                return OUTPUT_CHUNK
            rows += self._program.sz_w + len(self.expressions)
        return max(1, OUTPUT_CHUNK_BYTES // (8 * max(rows, 1)))

    def _use_vm(self, reason):
        self.backend, self.backend_reason = "VM", reason

    def _spans(self, start, stop):
        k = self.chunk
        return [(a, min(a + k, stop)) for a in range(start, stop, k)]

    # -- the virtual machine ----------------------------------------------------------------
    def _mapped(self, k=None):
        """The selection function of the expressions mapped over ``k`` times (default one
        chunk)."""
        f = self.model.selection_function(self.expressions)
        return f.map("selection_chunk", "serial", k or self.chunk, [2], [])

    def _buffers(self, F, p):
        """A buffer of ``F`` (:meth:`_mapped`) over one chunk: its inputs (x, z and t per
        output time, p shared) and output as numpy arrays (Fortran order)."""
        m, k = self.model, self.chunk
        buf, ev = F.buffer()
        xb = np.zeros((m.nx, k), order="F")
        zb = np.zeros((m.nz, k), order="F")
        tb = np.zeros((1, k), order="F")
        pb = np.ascontiguousarray(p, dtype=float).copy()
        yb = np.zeros((len(self.expressions), k), order="F")
        keep = []
        for name, a in (("x", xb), ("z", zb), ("p", pb), ("t", tb)):
            flat = a.reshape(-1, order="F")
            keep.append(flat)
            if flat.size:
                buf.set_arg(F.index_in(name), memoryview(flat))
        flat = yb.reshape(-1, order="F")
        keep.append(flat)
        if flat.size:
            buf.set_res(0, memoryview(flat))
        return {"buf": buf, "ev": ev, "x": xb, "z": zb, "t": tb, "p": pb, "y": yb,
                "keep": keep}

    def _expressions(self, res, a, b, B):
        """The expressions over the output times a..b (b - a <= chunk), evaluated once in
        the buffers ``B`` (:meth:`_buffers`)."""
        k = b - a
        for name, src in (("x", res.x), ("z", res.z), ("t", res.t[None, :])):
            dst = B[name]
            if dst.shape[0]:
                dst[:, :k] = src[:, a:b]
                dst[:, k:] = src[:, b - 1:b]  # padding: a valid time, values discarded
        B["ev"]()  # CasADi's evaluation releases the GIL: chunks run in parallel threads
        with self._lock:
            self.calls += 1
        return B["y"][:, :k]

    def _vm(self, res, spans):
        """The expressions' values of each span in the VM, up to ``threads`` chunks
        evaluated ahead in worker threads, each with buffers of its own, while the caller
        uses the last one."""
        F = self._mapped()
        if self.threads == 1 or len(spans) == 1:
            B = self._buffers(F, res.p)
            for a, b in spans:
                yield self._expressions(res, a, b, B)
            return
        local = threading.local()

        def work(span):
            if not hasattr(local, "B"):
                local.B = self._buffers(F, res.p)
            return self._expressions(res, *span, local.B).copy()

        with ThreadPoolExecutor(self.threads, thread_name_prefix="ltd-outputs") as pool:
            todo, pending = deque(spans), deque()
            while todo or pending:
                while todo and len(pending) < self.threads:
                    pending.append(pool.submit(work, todo.popleft()))
                yield pending.popleft().result()

    # -- numpy ------------------------------------------------------------------------------
    def _numpy(self, res, a, b):
        """The expressions over the output times a..b by the numpy program (valid until
        its next evaluation)."""
        self.calls += 1
        return self._program([res.x[:, a:b], res.z[:, a:b], res.p, res.t[None, a:b]],
                             b - a)

    def _matches_vm(self, res, a, E):
        """Whether the numpy values ``E`` of the times from ``a`` on are the VM's on the
        first OUTPUT_VERIFY_TIMES of them (bit for bit, NaN for NaN)."""
        k = min(OUTPUT_VERIFY_TIMES, E.shape[1])
        F = self.model.selection_function(self.expressions).map(k)
        R = np.asarray(F(res.x[:, a:a + k], res.z[:, a:a + k], res.p, res.t[None, a:a + k]))
        E = E[:, :k]
        nan = np.isnan(R)
        return bool(np.array_equal(R, E, equal_nan=True)  # a NaN's sign is no value's
                    and np.array_equal(np.signbit(R) & ~nan, np.signbit(E) & ~nan))

    def _evaluated(self, res, spans):
        """The expressions' values of each span ``(a, b)`` in turn (None without
        expressions): numpy's, or the VM's (see the module)."""
        if not self.expressions:
            yield from (None for _ in spans)
            return
        if self.backend != "VM":
            E = self._numpy(res, *spans[0])
            if self._matches_vm(res, spans[0][0], E):
                self.backend = "numpy"
                try:
                    yield E
                    for a, b in spans[1:]:
                        yield self._numpy(res, a, b)
                finally:
                    self._program.release()
                return
            self._use_vm("the numpy program's values differ from the VM's")
            spans = self._spans(spans[0][0], spans[-1][1])  # in the VM's chunks
        self.backend = "VM"
        yield from self._vm(res, spans)

    def chunks(self, res, start=0, stop=None):
        """``(a, b, Y)`` for each chunk of output times ``a..b`` of ``res`` (those from
        ``start`` to ``stop``, default all): ``Y`` holds the names' values there (one row
        per name; valid until the next chunk)."""
        n = res.t.size if stop is None else stop
        self._prepare(n - start)
        take = {kind: (np.array([r for r, (k, _) in enumerate(self.rows) if k == kind],
                                dtype=int),
                       [i for k, i in self.rows if k == kind]) for kind in "xzpe"}
        known = [(r, i) for r, (k, i) in enumerate(self.rows) if k == "k"]
        out = None
        a = start
        for E in self._evaluated(res, self._spans(start, n)):
            b = min(n, a + (self.chunk if E is None else E.shape[1]))
            if out is None or out.shape[1] < b - a:
                out = np.empty((len(self.names), b - a))
            Y = out[:, :b - a]
            # one copy per kind of source, not per name (a summary reads hundreds)
            for kind, src in (("x", res.x), ("z", res.z), ("e", E)):
                rows, idx = take[kind]
                if rows.size:
                    Y[rows] = src[idx, a:b] if kind != "e" else src[idx]
            rows, idx = take["p"]
            if rows.size:
                Y[rows] = res.p[idx][:, None]
            for r, values in known:
                Y[r] = values[a:b]
            yield a, b, Y
            a = b

    def _halves(self, n, workers):
        """The spans of output times evaluated by separate processes: the whole run, or
        with ``workers`` 2 (default ``forked.default_workers()``: while a core is idle) and
        at least two chunks of numpy work, its two halves (split at a chunk)."""
        self._prepare(n)  # the program built once, before any fork
        if self.expressions and self.backend != "VM" and n >= 2 * self.chunk and (
                default_workers() if workers is None else workers) > 1:
            m = (n // 2 // self.chunk) * self.chunk
            return [(0, m), (m, n)]
        return [(0, n)]

    def evaluate(self, res, workers=None):
        """The names' values over all of ``res.t``: an array (len(names), len(t)).  With
        two ``workers`` (:meth:`_halves`) the second half of the times is evaluated by a
        forked child at once (ltdmodel.solvers.forked; the same values: each process runs
        the same program, checked against the VM on its first chunk)."""
        n = res.t.size
        Y = np.empty((len(self.names), n))
        halves = self._halves(n, workers)

        def part(a, b):
            out = Y if len(halves) == 1 else np.empty((len(self.names), b - a))
            for c, d, C in self.chunks(res, a, b):
                out[:, c - a:d - a] = C
            return None if len(halves) == 1 else out

        done = in_forks([functools.partial(part, a, b) for a, b in halves], len(halves))
        for (a, b), values in zip(halves, done):
            if isinstance(values, Exception):  # a child that failed: its half here
                values = part(a, b)
            if values is not None:
                Y[:, a:b] = values
        return Y

    def reduce(self, res, reduction, workers=None):
        """The names' values over all of ``res.t`` handed chunk by chunk to a reduction,
        which is returned: memory is one chunk and what the reduction keeps, not the names
        over every time.  ``reduction(a, b)`` makes the reduction of the output times
        a..b: an object with ``add(a, b, Y)`` (``Y``: the names over one chunk, valid until
        the next) and ``merge(later)`` (the reduction of the times after its own, merged
        into it; returns the merged one).  With two ``workers`` (:meth:`_halves`) the second
        half is reduced by a forked child and merged (the same values, as
        :meth:`evaluate`)."""
        halves = self._halves(res.t.size, workers)

        def part(a, b):
            out = reduction(a, b)
            for c, d, Y in self.chunks(res, a, b):
                out.add(c, d, Y)
            return out

        done = in_forks([functools.partial(part, a, b) for a, b in halves], len(halves))
        merged = None
        for (a, b), part_done in zip(halves, done):
            if isinstance(part_done, Exception):  # a child that failed: its half here
                part_done = part(a, b)
            merged = part_done if merged is None else merged.merge(part_done)
        return merged
