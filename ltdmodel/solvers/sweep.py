"""Scenario sweeps: one compiled model, many parameter sets; in this process, in local
worker processes, or on a Dask cluster.

A sweep has a *target* and a list of *scenarios*.  A scenario is a dict of model
quantities to set (parameter names go to ``params=``, state names to ``initial=``;
SI units, as everywhere in the model).  The target says how to build the model and
what to report of each run; it is a small picklable description, so that what travels
to a worker is the description, never the compiled model: each worker builds the model
once (compiled C comes from the on-disk cache, ltdmodel.codegen.library) and keeps it for every
scenario it is given.

* :class:`ModelTarget` -- your own model: a picklable function returning the component
  tree, the output times, a picklable metrics function of the Result, IDAS options;
* ``ltdmodel.cli.registry.StudyTarget`` -- a registered study that provides ``prepare``
  (``ltd sweep full-braking ...``);
* ``ltdmodel.components.train.run.ConsistTarget`` -- a consist file as ``ltd simulate``
  runs it (``ltd sweep CONSIST.toml ...``).

A target is any picklable object with a ``key`` (hashable: what a worker caches the
prepared model under) and ``prepare()`` returning ``(model, evaluate)``, with
``evaluate(params, initial) -> dict of metrics``; the framework never needs to know the
component library or the studies.  A target may also name *selections* and *derived
quantities* of its own: ``groups(model)`` returns ``{name: [member names]}`` (a consist:
``C80.mass``, ``wagons.load``), and ``resolve(scenario)`` turns a scenario written with
those names into model names (a group's value given to each member; a wagon's
``load`` fraction into its mass).  In :func:`grid` a group is one axis, every member at
the same value; in :func:`samples` each member is drawn independently, as a pattern's
matches are.

``sweep(target, scenarios, executor=None)`` runs them: ``executor`` ``"inline"`` (this
process), ``None`` or ``"processes"`` (local worker processes, the default; ``workers``
of them), or a ``distributed.Client`` (Dask; ``pip install ".[dask]"``).  Results come back
in scenario order, whatever the executor and number of workers: the same scenarios give
the same rows.  A scenario whose simulation fails is a row with ``status`` "failed", its
``error`` and, for solver failures, ``time_reached_s``; the others go on.  A worker process
lost mid-sweep costs no rows: its scenarios are submitted again (locally to a new pool, on
Dask through the scheduler's own retries).

Scenario lists: :func:`grid` (a full factorial of ``START:STOP:N`` ranges) and
:func:`samples` (independent random draws, ``normal:MEAN:STD`` or ``uniform:LOW:HIGH``,
from one seed).  A name may be a pattern (``veh*.mass``, ``unit.h*``) that is expanded on
the model's parameter names, each match drawn independently: per-wagon variation of any
per-vehicle parameter.
"""

import concurrent.futures as cf
import csv
import fnmatch
import itertools
import math
import multiprocessing
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ltdmodel.errors import ModelError, SimulationError

__all__ = ["ModelTarget", "SweepResult", "grid", "samples", "sweep"]

#: what a worker keeps between scenarios: target key -> prepared runner
_PREPARED = {}


# ---- targets -----------------------------------------------------------------------------
@dataclass(frozen=True)
class ModelTarget:
    """Your own model.  ``build``: picklable zero-argument function (module level)
    returning the component tree; ``t``: output times (s); ``metrics``: picklable
    function ``(Result) -> dict``; ``options``: IDAS options for ``simulate``."""

    build: object
    t: tuple
    metrics: object
    options: tuple = ()
    name: str = "model"

    def __init__(self, build, t, metrics, options=None, name=None):
        object.__setattr__(self, "build", build)
        object.__setattr__(self, "t", tuple(float(x) for x in np.ravel(t)))
        object.__setattr__(self, "metrics", metrics)
        object.__setattr__(self, "options", tuple(sorted((options or {}).items())))
        object.__setattr__(self, "name", name or getattr(build, "__name__", "model"))

    @property
    def key(self):
        return ("model", getattr(self.build, "__module__", ""),
                getattr(self.build, "__qualname__", repr(self.build)), self.t, self.options)

    def prepare(self):
        from ltdmodel.compiler import compile as compile_
        from ltdmodel.solvers.simulate import simulate

        model = compile_(self.build())
        t, opts, metrics = np.array(self.t), dict(self.options), self.metrics

        def evaluate(params, initial):
            res = simulate(model, t, params=params, initial=initial, progress=False, **opts)
            out = dict(metrics(res))
            out.setdefault("solver_steps", int(res.stats.get("nsteps", 0)))
            return out

        return model, evaluate


# ---- scenarios ---------------------------------------------------------------------------
def parse_range(spec, name):
    try:
        a, b, n = spec.split(":")
        a, b, n = float(a), float(b), int(n)
    except ValueError:
        raise ModelError(f"sweep: {name}={spec!r} must be START:STOP:N, e.g. "
                         f"{name}=0.2:0.4:5") from None
    if n < 1 or not (math.isfinite(a) and math.isfinite(b)):
        raise ModelError(f"sweep: {name}={spec!r}: N must be at least 1 and the ends finite")
    return np.linspace(a, b, n) if n > 1 else np.array([a])


def grid(**ranges):
    """Full factorial of ranges: ``grid(h1=(0.2, 0.4, 3), reduction="50e3:170e3:4")``
    (a tuple (start, stop, n) or a "START:STOP:N" string); first name varies slowest."""
    axes = []
    for name, r in ranges.items():
        spec = r if isinstance(r, str) else ":".join(str(x) for x in r)
        axes.append([(name, float(v)) for v in parse_range(spec, name)])
    return [dict(combo) for combo in itertools.product(*axes)]


def parse_distribution(spec, name):
    kind, *args = spec.split(":")
    try:
        args = [float(a) for a in args]
    except ValueError:
        args = None
    if kind == "normal" and args and len(args) == 2 and args[1] >= 0:
        return lambda rng, n: rng.normal(args[0], args[1], n)
    if kind == "uniform" and args and len(args) == 2 and args[1] >= args[0]:
        return lambda rng, n: rng.uniform(args[0], args[1], n)
    raise ModelError(f"sweep: {name}={spec!r} must be normal:MEAN:STD or uniform:LOW:HIGH")


def samples(n, seed, names=None, groups=None, **dists):
    """``n`` random scenarios from ``seed``: ``samples(8, 1, h1="normal:0.32:0.02")``.
    A pattern name (``veh*.mass``) is expanded on ``names`` (the model's parameter names),
    a group name on its members (``groups``: {name: [member names]}, a target's
    ``groups(model)``), and each match drawn independently."""
    if n < 1:
        raise ModelError(f"sweep: --samples must be at least 1, got {n}")
    rng = np.random.default_rng(seed)
    columns = {}
    for pattern, spec in dists.items():
        draw = parse_distribution(spec, pattern)
        matches = [pattern]
        if groups and pattern in groups:
            matches = list(groups[pattern])
        elif any(c in pattern for c in "*?["):
            matches = [m for m in (names or []) if fnmatch.fnmatchcase(m, pattern)]
            if not matches:
                raise ModelError(f"sweep: the pattern {pattern!r} matches no parameter")
        for m in matches:
            columns[m] = draw(rng, n)
    return [{k: float(v[i]) for k, v in columns.items()} for i in range(n)]


# ---- running -----------------------------------------------------------------------------
def _runner(target):
    key = target.key
    if key not in _PREPARED:
        _PREPARED[key] = target.prepare()
    return _PREPARED[key]


def resolve(target, scenario):
    """The scenario in model names: the target's ``resolve`` (selections, derived
    quantities) where it has one."""
    fn = getattr(target, "resolve", None)
    return fn(scenario) if fn is not None else dict(scenario)


def split(model, scenario):
    """A scenario (in model names) as (params, initial) of ``model``, every name checked."""
    params, initial = {}, {}
    for name, value in scenario.items():
        if name in model._sindex:
            initial[name] = value
        else:
            model.parameter_index(name)  # raises, with a suggestion, for an unknown name
            params[name] = value
    return params, initial


def run_scenario(target, index, scenario):
    """One row: the scenario's inputs, ``status``, the metrics or the error.  Runs where it
    is called (a worker): the model is prepared once per process."""
    row = {"scenario": index, **scenario}
    t0 = time.perf_counter()
    try:
        model, evaluate = _runner(target)
        t1 = time.perf_counter()
        row["prepare_time_s"] = t1 - t0  # the worker's one build of the model, else ~0
        params, initial = split(model, resolve(target, scenario))
        row.update(evaluate(params, initial))
        row["evaluate_time_s"] = time.perf_counter() - t1
        row["status"] = "ok"
    except SimulationError as err:
        row.update(status="failed", error=str(err), time_reached_s=err.time_reached)
    except (ModelError, RuntimeError, ValueError, ArithmeticError) as err:
        row.update(status="failed", error=str(err))
    row["sweep_wall_time_s"] = time.perf_counter() - t0
    row["worker_pid"] = os.getpid()
    return row


@dataclass
class SweepResult:
    """Rows in scenario order; ``metric``: the headline metric for the summary."""

    rows: list
    metric: str | None = None
    wall_time_s: float = 0.0
    executor: str = ""
    resubmitted: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def failures(self):
        return [r for r in self.rows if r.get("status") != "ok"]

    def values(self, metric=None):
        m = metric or self.metric
        # a metric may be None in a row (no buff in that scenario: max_buff_kN)
        return np.array([r[m] for r in self._rows_with(m)], dtype=float)

    def _rows_with(self, metric):
        return [r for r in self.rows if r.get("status") == "ok" and r.get(metric) is not None]

    def summary(self):
        """Counts, the worst scenario and percentiles of the headline metric."""
        out = {"scenarios": len(self.rows), "failed": len(self.failures),
               "wall_time_s": self.wall_time_s, "executor": self.executor}
        v = self.values()
        if self.metric and v.size:
            worst = max(self._rows_with(self.metric), key=lambda r: r[self.metric])
            out.update({"metric": self.metric, "worst": worst[self.metric],
                        "worst_scenario": worst["scenario"],
                        **{f"p{q}": float(np.percentile(v, q)) for q in (50, 90, 99)}})
        return out

    def columns(self):
        cols = []
        for r in self.rows:
            cols += [k for k in r if k not in cols and not isinstance(r[k], (list, dict))]
        return cols

    def to_csv(self, path):
        cols = self.columns()
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
            w.writeheader()
            for r in self.rows:
                w.writerow({k: r.get(k, "") for k in cols})

    def to_parquet(self, path):
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ModelError("sweep: Parquet output needs pyarrow (pip install pyarrow); "
                             "CSV needs nothing") from None
        cols = self.columns()
        pq.write_table(pa.Table.from_pylist([{k: r.get(k) for k in cols} for r in self.rows]),
                       path)

    def histogram(self, path):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        ax.hist(self.values(), bins=max(5, min(40, len(self.rows) // 4)))
        ax.set_xlabel(self.metric)
        ax.set_ylabel("scenarios")
        ax.set_title(f"{len(self.rows)} scenarios, {len(self.failures)} failed")
        ax.grid(True)
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        return str(path)


class _LogProgress:
    """Progress to the ``ltdmodel`` logger when stderr is not a terminal (a batch job, a
    CI log): a line at each tenth of the scenarios, with the elapsed time."""

    def __init__(self, total):
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.step = max(1, total // 10)

    def update(self):
        self.done += 1
        if self.done % self.step == 0 or self.done == self.total:
            import logging

            logging.getLogger("ltdmodel").info(
                "sweep: %d of %d scenarios done, %.1f s", self.done, self.total,
                time.perf_counter() - self.t0)

    def close(self):
        pass


def _progress(total, enabled):
    """A tqdm bar on a terminal (``enabled`` True), progress lines on the log ("log"),
    or nothing (False)."""
    if not enabled:
        return None
    if enabled == "log":
        return _LogProgress(total)
    from tqdm import tqdm

    return tqdm(total=total, desc="scenarios", unit="run", leave=False)


def run_in_worker(target, index, scenario):
    """:func:`run_scenario` in a sweep's worker process (local or Dask): the compiled
    residual and Jacobian on one thread (``ltdmodel.codegen.library.set_threads``), since
    two workers already fill two cores."""
    from ltdmodel.codegen import library

    library.set_threads(1)
    return run_scenario(target, index, scenario)


def _inline(target, scenarios, bar):
    rows = []
    for i, s in enumerate(scenarios):
        rows.append(run_scenario(target, i, s))
        if bar is not None:
            bar.update()
    return rows, 0


def _processes(target, scenarios, workers, bar, retries):
    """Local worker processes ('spawn': no forked CasADi state).  A pool broken by a lost
    worker is replaced and the unfinished scenarios submitted again."""
    rows, todo, resubmitted = {}, list(range(len(scenarios))), 0
    ctx = multiprocessing.get_context("spawn")
    for _ in range(retries + 1):
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(run_in_worker, target, i, scenarios[i]): i for i in todo}
            for fut in cf.as_completed(futures):
                i = futures[fut]
                try:
                    rows[i] = fut.result()
                except cf.process.BrokenProcessPool:
                    continue  # its worker died: run it again in a fresh pool
                if bar is not None:
                    bar.update()
        lost = [i for i in todo if i not in rows]
        if not lost:
            break
        resubmitted += len(lost)
        todo = lost
    for i in todo:
        if i not in rows:
            rows[i] = {"scenario": i, **scenarios[i], "status": "failed",
                       "error": f"worker process lost {retries + 1} times"}
    return [rows[i] for i in range(len(scenarios))], resubmitted


def _dask(client, target, scenarios, bar, retries):
    futures = [client.submit(run_in_worker, target, i, s, pure=False, retries=retries,
                             key=f"ltd-scenario-{i}-{os.getpid()}-{time.time_ns()}")
               for i, s in enumerate(scenarios)]
    rows = [None] * len(scenarios)
    from distributed import as_completed

    index = {f.key: i for i, f in enumerate(futures)}
    for fut in as_completed(futures):
        rows[index[fut.key]] = fut.result()
        if bar is not None:
            bar.update()
    return rows, 0


def connect(scheduler):
    """A ``distributed.Client`` for ``tcp://HOST:PORT``, or a clear error without Dask."""
    try:
        from distributed import Client
    except ImportError:
        raise ModelError("sweep: --scheduler needs Dask: pip install \".[dask]\" "
                         "(the local sweep needs nothing)") from None
    return Client(scheduler)


def sweep(target, scenarios, executor=None, *, workers=None, metric=None, progress=None,
          retries=2):
    """Run ``scenarios`` (list of dicts) on ``target``; returns a :class:`SweepResult`.

    ``executor``: "inline", None / "processes" (local processes; ``workers``, default the
    number of cores), or a ``distributed.Client``.  ``progress``: None (a bar on a
    terminal, else a line on the ``ltdmodel`` log at each tenth), True, "log" or False.
    ``metric``: the headline metric of the summary (default: the target's
    ``max_coupler_force_kN`` if present)."""
    scenarios = [dict(s) for s in scenarios]
    if not scenarios:
        raise ModelError("sweep: no scenarios")
    if progress is None:  # a bar on a terminal, else lines on the log
        import sys

        progress = True if sys.stderr.isatty() else "log"
    bar = _progress(len(scenarios), progress)
    t0 = time.perf_counter()
    try:
        if executor == "inline":
            rows, again = _inline(target, scenarios, bar)
            name = "inline"
        elif executor in (None, "processes"):
            n = workers or os.cpu_count() or 1
            rows, again = _processes(target, scenarios, n, bar, retries)
            name = f"processes x{n}"
        elif hasattr(executor, "submit") and hasattr(executor, "scheduler_info"):
            rows, again = _dask(executor, target, scenarios, bar, retries)
            name = "dask"
        else:
            raise ModelError(f"sweep: executor must be 'inline', 'processes' or a "
                             f"distributed.Client, got {executor!r}")
    finally:
        if bar is not None:
            bar.close()
    ok = [r for r in rows if r.get("status") == "ok"]
    if metric is None and ok and "max_coupler_force_kN" in ok[0]:
        metric = "max_coupler_force_kN"
    return SweepResult(rows, metric, time.perf_counter() - t0, name, again)


def write_outputs(result, out=None, csv_path=None):
    """CSV (and Parquet beside it when pyarrow is installed) and, with ``out``, the
    histogram; returns the paths written."""
    written = []
    if csv_path:
        result.to_csv(csv_path)
        written.append(str(csv_path))
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            pass
        else:
            pq = Path(csv_path).with_suffix(".parquet")
            result.to_parquet(pq)
            written.append(str(pq))
    if out and result.metric and result.values().size:
        Path(out).mkdir(parents=True, exist_ok=True)
        written.append(result.histogram(Path(out) / "sweep_histogram.png"))
    return written
