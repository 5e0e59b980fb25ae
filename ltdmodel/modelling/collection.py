"""The cyclic garbage collector paused while a large model is built (a Train, and the
whole build of `ltd run`: components.train.record.built).

Building a train allocates hundreds of thousands of small Python objects (an SX wrapper
per CasADi call, a declaration per parameter or variable) and frees almost none, so
the collector's generation-2 passes, each walking every live object, grow with the
train: at 848 vehicles they were about a fifth of the construction's CPU time
(benchmarks/results/trainbuild7.txt).  What a build creates is kept by the model, so
collecting during it finds nothing; the collector runs again when it is over.
"""

import gc
from contextlib import contextmanager
from functools import wraps


@contextmanager
def collection_paused():
    """Within it the cyclic collector does not run (reference counting still frees);
    its state before is restored after (a caller that paused it keeps it paused)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def built_without_collection(fn):
    """Decorator: ``fn`` runs within :func:`collection_paused` (a large model's
    constructor)."""
    @wraps(fn)
    def run(*args, **kwargs):
        with collection_paused():
            return fn(*args, **kwargs)

    return run
