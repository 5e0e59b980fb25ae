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
figures use unless told) is OUTPUT_WORKERS only if the machine had a core's worth of idle
time (IDLE_CORE) while the run integrated (:func:`mark_idle`; the load average where there
is no mark), else 1 (measured on a loaded 2-core machine, two processes took 1.1x the time
of one: benchmarks/results/bench_outputs_a.txt; the 1-minute load average still counts a
run that just ended, which is why the integration's own idle time is the measure).
"""

import os
import pickle
import threading

from ltdmodel.config import IDLE_CORE, OUTPUT_WORKERS


def can_fork():
    """Whether :func:`in_forks` may fork: POSIX, and this the only Python thread."""
    return hasattr(os, "fork") and threading.active_count() == 1


#: the machine's CPU times when :func:`mark_idle` was called (an empty list: never)
_MARK = []


def cpu_times():
    """(idle, total) CPU time of the whole machine, in clock ticks, from Linux's
    /proc/stat (idle and iowait count as idle); None where there is no /proc/stat."""
    try:
        with open("/proc/stat") as fh:
            ticks = [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return ticks[3] + ticks[4], sum(ticks[:8])


def mark_idle():
    """Start measuring the machine's idle time (the run calls this before integrating)."""
    _MARK[:] = [cpu_times()]


def idle_cores():
    """Cores idle on average since :func:`mark_idle` (Linux /proc/stat); without a mark or
    /proc/stat: the cores the 1-minute load average leaves (0 if there is none either)."""
    now = cpu_times()
    if _MARK and _MARK[0] is not None and now is not None and now[1] > _MARK[0][1]:
        idle, total = now[0] - _MARK[0][0], now[1] - _MARK[0][1]
        return (os.cpu_count() or 1) * idle / total
    try:
        return (os.cpu_count() or 1) - os.getloadavg()[0]
    except OSError:  # no load average here
        return 0.0


def default_workers():
    """OUTPUT_WORKERS if at least IDLE_CORE cores were idle (:func:`idle_cores`), else 1."""
    return OUTPUT_WORKERS if idle_cores() >= IDLE_CORE else 1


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
