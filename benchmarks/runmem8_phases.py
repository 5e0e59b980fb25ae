"""Where the resident memory of one ``ltd simulate`` process goes, phase by phase.

tracemalloc does not see CasADi's C++ allocations, so this reads the kernel's counters:
at every boundary of a phase (the entry and the exit of the functions main() wraps: the
train build, the compile, the integrator, the run, the summary, the CSV, the figures) it
records the process's resident set (``VmRSS``) and the peak since the last boundary
(``VmHWM``, reset at every boundary by writing 5 to ``/proc/self/clear_refs``), so each
segment's peak is its own.  The peak of the run is the largest segment peak
(``ru_maxrss`` is reset too and is not read).  Forked children (the CSV's second part,
the figures) are not counted: their resident pages are mostly the parent's, shared.

Usage: PYTHONPATH=TREE python benchmarks/runmem8_phases.py SIMULATE-ARGS...  prints one
JSON object: {"segments": [[label, peak_MB, rss_MB_at_end], ...], "peak_MB": ...,
"trajectory_sha256": [...], "summary": the command's --json (its peak_memory_MB, read
from ``ru_maxrss`` after the resets, is not the run's peak: ``peak_MB`` is)}.
Measurement only (benchmarks/runmem8.py runs it on the trees it compares).
"""

import functools
import hashlib
import json
import sys


def status():
    """(VmRSS, VmHWM) of this process, MB."""
    out = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(("VmRSS:", "VmHWM:")):
                k, v = line.split(":")
                out[k] = int(v.split()[0]) / 1024
    return out["VmRSS"], out["VmHWM"]


SEGMENTS = []
_STACK = ["start"]
#: sha256 of the trajectory (X, Z) of each Result made (before/after: the same run)
TRAJECTORIES = []


def close(label):
    """Close the segment running now under ``label``: its peak and the resident set at
    its end; the next segment's peak starts from here."""
    rss, hwm = status()
    SEGMENTS.append([label, round(hwm, 1), round(rss, 1)])
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")


def wrap(obj, attr, name):
    """``obj.attr`` as a phase ``name``: the segment before it closes under the label
    running then, its own at its return, and what follows is ``... / after name``."""
    f = getattr(obj, attr)

    @functools.wraps(f)
    def wrapped(*a, **k):
        close(_STACK[-1])
        outer = _STACK[-1]
        _STACK.append(name)
        try:
            return f(*a, **k)
        finally:
            close(_STACK.pop())
            _STACK[-1] = f"{outer.split(' / after ')[0]} / after {name}"

    setattr(obj, attr, wrapped)


def hashing_result(cls):
    """``cls`` (Result) with the sha256 of the trajectory it is given recorded."""
    import numpy as np

    def make(model, t, X, Z, *a, **k):
        h = hashlib.sha256()
        for A in (X, Z):  # the buffers themselves (no copy: the peak is not moved)
            h.update(memoryview(np.ravel(A, order="K")))
        TRAJECTORIES.append(h.hexdigest())
        return cls(model, t, X, Z, *a, **k)
    return make


def main(argv):
    rss0, _ = status()
    SEGMENTS.append(["python", round(rss0, 1), round(rss0, 1)])
    _STACK[-1] = "imports"
    from ltdmodel.cli import ltd, registry  # the command's own imports

    run = registry.consist_runner()  # ltd simulate imports it before the build
    import ltdmodel
    from ltdmodel.solvers import result, simulate

    wrap(run, "consist_train", "train build")
    wrap(ltdmodel, "compile", "compile")
    wrap(simulate, "integrator", "integrator")
    wrap(simulate._Run, "__init__", "run buffers")
    wrap(simulate._Run, "__call__", "the run")
    simulate.Result = hashing_result(simulate.Result)
    wrap(simulate, "Result", "result")
    wrap(run, "summarise", "summary")
    wrap(result.Result, "to_csv", "csv")
    wrap(run, "plots", "figures")
    close(_STACK[-1])
    _STACK[-1] = "cli"
    status_code = ltd.main(["simulate", *argv])
    close(_STACK[-1])
    return {"status": status_code, "segments": SEGMENTS, "trajectory_sha256": TRAJECTORIES,
            "base_MB": next(s[2] for s in SEGMENTS if s[0] == "imports"),
            "peak_MB": max(s[1] for s in SEGMENTS)}


if __name__ == "__main__":
    import contextlib
    import io

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        out = main(sys.argv[1:])
    if "--json" in sys.argv:  # the command's summary (its peak_memory_MB: see above)
        out["summary"] = json.loads(text.getvalue()[text.getvalue().index("{"):])
    print(json.dumps(out))
