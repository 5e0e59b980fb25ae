"""Result of a simulation: the states of a run, named quantities on demand, export."""

import csv
import functools
import importlib.util
import io
import os
import shutil
import zipfile

import numpy as np

from ltdmodel.config import CSV_ROWS, CSV_WRITERS, NPZ_NAMES_PER_PASS, csv_writer
from ltdmodel.errors import ModelError
from ltdmodel.solvers.forked import can_fork, default_workers, in_forks
from ltdmodel.solvers.outputs import Selection


class Result:
    """Time grid ``t`` (s), the states ``x``, algebraic variables ``z`` and parameters ``p``
    of a run; every other named quantity is computed when asked for.

    ``res["wagon12.v"]`` is an array over ``t`` (a state or algebraic variable: a row of
    the trajectory; anything else: evaluated for that name only,
    :mod:`ltdmodel.solvers.outputs`); ``res.evaluate(names)`` gives several at once (one
    row each, one pass over the grid); ``res.names`` lists every name.
    ``res.stats`` holds IDAS's counters (``nsteps``, ``netfails``, ...) and which path
    integrated (``backend``: "C grouped", "C flat" or "SX VM"; ``backend_reason``: why);
    ``res.wall_time`` is the integration wall time (s), ``res.cpu_time`` its process CPU
    time (s; on a shared machine the steadier measure of the two), ``res.build_time`` the
    time spent building the integrator (zero when it came from the model's cache).
    """

    def __init__(self, model, t, X, Z, p, *, stats, wall_time, build_time, options,
                 cpu_time=None):
        self.model = model
        self.t = t
        self.x = X
        self.z = Z
        self.p = p
        self.stats = stats
        self.wall_time = wall_time
        self.cpu_time = cpu_time
        self.build_time = build_time
        self.options = options
        self._y = None
        self._memo = {}  # name -> values of quantities evaluated lately (bounded: _remember)

    @property
    def names(self):
        return list(self.model.observable_names)

    def selection(self, names, chunk=None, known=None):
        """The :class:`~ltdmodel.solvers.outputs.Selection` of ``names`` (``chunk``: output
        times per evaluation, default by the memory bound of ltdmodel.config's
        OUTPUT_CHUNK_BYTES; ``known``: name -> values already computed)."""
        return Selection(self.model, names, chunk, known)

    def evaluate(self, names, chunk=None):
        """The quantities ``names`` over ``t``: an array (len(names), len(t)), computed in
        chunks of ``chunk`` output times from the states (only these names; those
        evaluated lately are reused, see :meth:`_remember`)."""
        names = list(names)
        Y = self.selection(names, chunk, self._memo).evaluate(self)
        self._remember(names, Y)
        return Y

    def _remember(self, names, Y):
        """Keep the evaluated rows of ``Y`` (copies: :meth:`keep`)."""
        self.keep(names, Y, copy=True)

    def keep(self, names, Y, copy=False):
        """Keep the rows of ``Y`` (one per name of ``names``, over ``t``: a summary's
        coupler forces, read again by the CSV and the figures) while all that is kept holds
        at most as many values as the state trajectory: memory stays O(states x output
        times); the oldest go first.  States, algebraic variables and parameters are not
        kept (they are rows of the run already); ``copy``: keep copies, not the rows of
        ``Y`` themselves."""
        budget = max(self.x.size, self.t.size)
        sources = {n: k for n, (k, _) in zip(names, self.selection(names).rows)}
        for n, y in zip(names, Y):
            if sources[n] != "e" or n in self._memo or y.size > budget:
                continue
            while self._memo and (len(self._memo) + 1) * y.size > budget:
                self._memo.pop(next(iter(self._memo)))
            self._memo[n] = y.copy() if copy else y

    @property
    def values(self):
        """Every named quantity (``names``) as an array (len(names), len(t)), computed once
        and kept: memory of every observable at every output time (prefer
        :meth:`evaluate` of the names needed)."""
        if self._y is None:
            self._y = self.evaluate(self.names)
        return self._y

    def __getitem__(self, name):
        m = self.model
        if name in m._sindex:
            return self.x[m._sindex[name]]
        if name in m.parameter_names:
            return np.full(self.t.size, self.p[m.parameter_index(name)])
        if self._y is not None:
            return self._y[m.observable_index(name)]
        if name in self._memo:
            return self._memo[name]
        return self.evaluate([name])[0]

    def __contains__(self, name):
        return name in self.model._oindex

    def param(self, name):
        """The value (SI) a parameter had in this run."""
        return float(self.p[self.model.parameter_index(name)])

    def final(self, name):
        return float(self[name][-1])

    def _columns(self, names):
        names = self.names if names is None else list(names)
        for n in names:
            if n not in self.model._oindex:
                self.model.observable_index(n)  # raises with suggestions
        return names

    def to_csv(self, path, names=None, chunk=None, workers=None, writer=None):
        """Write ``t`` and the chosen quantities (default all) as CSV, units in the header.

        The values are computed and written one chunk of output times at a time
        (:meth:`selection`), so memory stays at one chunk however long the run.  Each
        number is the shortest text that reads back to the same double, made by
        ``writer`` (default ``ltdmodel.config.csv_writer()``, "auto"): "arrow", pyarrow's
        CSV writer (in C; integers without ".0", exponents as ``1e-7``), or "python",
        Python's ``repr`` (as the csv module writes it); "auto" is "arrow" where pyarrow
        is installed.  The text of ``workers`` consecutive parts of the run (default
        ``ltdmodel.solvers.forked.default_workers()``: 2 while a core is idle) is made at
        once, the first here, the others in forked processes each into a file of its own
        beside ``path``, appended in order: the same file."""
        names = self._columns(names)
        rows = csv_rows(writer)
        info = self.model.info
        n = self.t.size
        parts = max(1, min(default_workers() if workers is None else int(workers), n))
        if not can_fork():
            parts = 1
        bounds = [n * k // parts for k in range(parts + 1)]
        header = io.StringIO(newline="")
        csv.writer(header).writerow(["t [s]"] + [f"{n} [{info[n].unit}]" if n in info else n
                                                 for n in names])
        with open(path, "wb") as fh:
            fh.write(header.getvalue().encode())
            fh.flush()  # nothing buffered is inherited by a forked part
            tasks = [functools.partial(self._csv_part, path, names, chunk, rows, k, a, b,
                                       fh if k == 0 else None)
                     for k, (a, b) in enumerate(zip(bounds, bounds[1:]))]
            done = in_forks(tasks, parts)
            try:
                for k, part in enumerate(done):
                    if isinstance(part, OSError) or (k == 0 and isinstance(part, Exception)):
                        raise part
                for k, part in enumerate(done[1:], start=1):
                    if isinstance(part, Exception):  # a worker that failed: its rows here
                        self._csv_part(path, names, chunk, rows, k, bounds[k],
                                       bounds[k + 1], fh)
                        continue
                    with open(part, "rb") as src:
                        shutil.copyfileobj(src, fh)
            finally:
                for part in done[1:]:
                    if isinstance(part, str) and os.path.exists(part):
                        os.remove(part)

    def _csv_part(self, path, names, chunk, rows, k, a, b, fh=None):
        """The CSV rows of the output times a..b, made by ``rows`` (:func:`csv_rows`), into
        the binary file ``fh`` or (``fh`` None) into the file ``path.part{k}``, whose name
        is returned."""
        part = None if fh is not None else f"{path}.part{k}"
        out = fh if fh is not None else open(part, "wb")
        try:
            sel = self.selection(names, chunk, self._memo)
            for c0, c1, Y in sel.chunks(self, a, b):
                rows(out, self.t[c0:c1], Y)
        finally:
            if fh is None:
                out.close()
        return part

    def to_npz(self, path, names=None):
        """``t`` and the chosen quantities (default all) as an ``.npz`` file (numpy's
        ``savez`` layout), written NPZ_NAMES_PER_PASS names at a time."""
        names = self._columns(names)
        with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
            _npz_entry(zf, "t", self.t)
            for k in range(0, len(names), NPZ_NAMES_PER_PASS):
                part = names[k:k + NPZ_NAMES_PER_PASS]
                for n, y in zip(part, self.evaluate(part)):
                    _npz_entry(zf, n, y)

    def to_dataframe(self, names=None):
        """A pandas DataFrame indexed by time (pandas is optional)."""
        try:
            import pandas as pd
        except ImportError as err:
            raise ModelError("to_dataframe() needs pandas: pip install pandas") from err
        names = self._columns(names)
        return pd.DataFrame(dict(zip(names, self.evaluate(names))),
                            index=pd.Index(self.t, name="t"))

    def __repr__(self):
        return (f"Result({self.model.name!r}, t = {self.t[0]:g}..{self.t[-1]:g} s, "
                f"{self.stats.get('nsteps', '?')} steps, {self.wall_time:.3f} s wall)")


def check_csv_writer(writer=None):
    """The name of the CSV writer ``writer`` (None: ``ltdmodel.config.csv_writer()``),
    checked without importing it (``ltd simulate --csv`` checks it before the run): a
    ModelError for a name that is not one of CSV_WRITERS, or "arrow" without pyarrow."""
    asked = csv_writer() if writer is None else writer
    if asked not in CSV_WRITERS:
        raise ModelError(f"to_csv: CSV writer {asked!r} is not one of "
                         f"{', '.join(CSV_WRITERS)} (writer= or LTDMODEL_CSV_WRITER)")
    if asked == "arrow" and importlib.util.find_spec("pyarrow") is None:
        raise ModelError(_NO_PYARROW)
    return asked


_NO_PYARROW = ("to_csv: the CSV writer 'arrow' needs pyarrow: pip install pyarrow (or the "
               "tables extra), or writer 'python'")


def csv_rows(writer=None):
    """The function ``rows(out, t, Y)`` of the CSV writer ``writer`` (see
    :meth:`Result.to_csv` and :func:`check_csv_writer`), which writes the rows (a time of
    ``t``, then its column of ``Y``) into the binary file ``out``."""
    asked = check_csv_writer(writer)
    if asked == "python":
        return _python_rows
    try:
        import pyarrow.csv  # noqa: F401 - the arrow writer's module
    except ImportError as err:
        if asked == "auto":
            return _python_rows
        raise ModelError(_NO_PYARROW) from err
    return _arrow_rows


def _python_rows(out, t, Y):
    """Write the rows into the binary file ``out`` as Python's ``repr`` of each number
    (the csv module's text), CSV_ROWS at a time: as Python floats and text a row takes
    ~100 bytes a value."""
    row = ",".join(["%r"] * (Y.shape[0] + 1))
    for r0 in range(0, t.size, CSV_ROWS):
        block = np.vstack([t[None, r0:r0 + CSV_ROWS], Y[:, r0:r0 + CSV_ROWS]]).T.tolist()
        out.write("".join([row % tuple(r) + "\r\n" for r in block]).encode())


def _arrow_rows(out, t, Y):
    """Write the rows into the binary file ``out`` by pyarrow's CSV writer (C++: each
    double's shortest round-trip text, without a header, CRLF as the csv module),
    CSV_ROWS at a time, in memory of the system allocator (a chunk's text at once, in
    arrow's own pool, took the 30-vehicle run's peak memory up by 55 MB; now the CSV's
    peak stays below the summary's).  Each column is handed over as its numpy buffer
    (``pyarrow.array`` of a numpy array would import pandas: 0.3 s, 50 MB)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    options = pacsv.WriteOptions(include_header=False, eol="\r\n")
    pool = pa.system_memory_pool()
    for r0 in range(0, t.size, CSV_ROWS):
        columns = [t[r0:r0 + CSV_ROWS]] + [y[r0:r0 + CSV_ROWS] for y in Y]
        arrays = [pa.Array.from_buffers(pa.float64(), c.size,
                                        [None, pa.py_buffer(np.ascontiguousarray(c, float))])
                  for c in columns]
        table = pa.Table.from_arrays(arrays, names=[str(k) for k in range(len(arrays))])
        sink = pa.BufferOutputStream(memory_pool=pool)
        pacsv.write_csv(table, sink, options, memory_pool=pool)
        out.write(memoryview(sink.getvalue()))


def _npz_entry(zf, name, array):
    """One array of an ``.npz`` file, as ``numpy.savez`` writes it."""
    with zf.open(name + ".npy", "w", force_zip64=True) as fh:
        np.lib.format.write_array(fh, np.asanyarray(array), allow_pickle=False)
