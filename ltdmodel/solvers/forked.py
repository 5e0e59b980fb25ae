"""Work of a run's post-processing split over forked processes (the CSV's text, figures).

Formatting two million numbers as text and rasterising figures are CPU work in Python,
one core at a time under the GIL.  :func:`in_forks` runs a list of tasks (callables
without arguments) spread over ``workers`` processes: this one and ``workers - 1``
children forked from it, which see the run's arrays as they are (copy-on-write, nothing
is sent to them) and send back each task's result, pickled, through a pipe.  Results
come back in the order of the tasks; a task that raises gives its exception object in its
place (the caller decides: a failed figure is a warning).

Forking is used only where it is safe: with ``os.fork`` (POSIX), no other Python thread
running (a child would inherit a lock it holds), more than one task and one worker; else
the tasks run here, one after the other, with the same results.  And a second process
pays only on a core nobody else uses: :func:`default_workers` (what the CSV and the
figures use unless told) is OUTPUT_WORKERS only while the load average leaves a core
idle, else 1 (measured on a loaded 2-core machine, two processes took 1.1x the time of
one: benchmarks/results/bench_outputs_a.txt).
"""

import os
import pickle
import threading

from ltdmodel.config import OUTPUT_WORKERS


def can_fork():
    """Whether :func:`in_forks` may fork: POSIX, and this the only Python thread."""
    return hasattr(os, "fork") and threading.active_count() == 1


def default_workers():
    """OUTPUT_WORKERS if the 1-minute load average leaves at least one core idle, else 1."""
    try:
        idle = (os.cpu_count() or 1) - os.getloadavg()[0]
    except OSError:  # no load average here
        idle = 0.0
    return OUTPUT_WORKERS if idle >= 1.0 else 1


def _run(task):
    try:
        return task()
    except Exception as err:  # noqa: BLE001 - handed back to the caller in its place
        return err


def _shares(n, workers):
    """Task indices of each worker, round robin (worker 0: this process)."""
    return [list(range(w, n, workers)) for w in range(workers)]


def in_forks(tasks, workers):
    """The results of ``tasks`` (see the module), in their order, computed in up to
    ``workers`` processes."""
    tasks = list(tasks)
    workers = min(int(workers), len(tasks))
    if workers < 2 or not can_fork():
        return [_run(t) for t in tasks]
    shares = _shares(len(tasks), workers)
    children = []
    for share in shares[1:]:
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: its share, pickled into the pipe, and out
            status = 0
            try:
                os.close(r)
                with os.fdopen(w, "wb") as fh:
                    pickle.dump([_picklable(_run(tasks[i])) for i in share], fh,
                                protocol=pickle.HIGHEST_PROTOCOL)
            except BaseException:  # noqa: BLE001 - the parent sees a missing result
                status = 1
            finally:
                os._exit(status)
        os.close(w)
        children.append((pid, r, share))
    results = [None] * len(tasks)
    for i in shares[0]:
        results[i] = _run(tasks[i])
    for pid, r, share in children:
        with os.fdopen(r, "rb") as fh:
            try:
                got = pickle.load(fh)
            except (EOFError, pickle.UnpicklingError) as err:
                got = [RuntimeError(f"worker process {pid} failed: {err}")] * len(share)
        os.waitpid(pid, 0)
        for i, value in zip(share, got):
            results[i] = value
    return results


def _picklable(value):
    """``value``, or for an exception that does not pickle, a RuntimeError of its text."""
    if isinstance(value, Exception):
        try:
            pickle.dumps(value)
        except Exception:  # noqa: BLE001
            return RuntimeError(f"{type(value).__name__}: {value}")
    return value
