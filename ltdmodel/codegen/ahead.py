"""Kernels compiled ahead: on a cold cache, the kernels of a small train of the same
vehicles, compiled into the store of compiled kernels in the background while the train
itself is built.

A template's kernel is the same C in every train (:mod:`ltdmodel.codegen.fused`: no group
size in it), and a small train of the same vehicles has the same templates (the study's
train with a few wagons: compiled in a small part of the train's time, its prototypes
then reused by the train's own construction).  Its kernels are compiled one at a time on a
thread of their own (waiting for gcc, not holding the interpreter), so gcc works on the
second CPU while the train's construction and compile passes run on the first; the
train's build then finds them in the store, waits for the one being compiled, and
compiles only its dispatch file and the kernels the small train did not have.  The store
is keyed by the kernels' C, flags and compiler as for any build, so nothing else changes:
a kernel the small train did not share is compiled as before, one it shared is the same
object.  The C is written on the calling thread (CasADi is called from one thread).
"""

import os
import shutil
import tempfile
import threading
from pathlib import Path

_LOCK = threading.Lock()
#: stored kernel -> [state, event set when done]: "pending", "running", "claimed" (by a
#: build, which compiles it itself) or "done"
_ITEMS = {}


def _after_fork():
    """In a forked child: no thread compiles ahead there (its builds compile their own
    kernels; the parent's lock and items, which its threads may have held, are left)."""
    global _LOCK, _ITEMS
    _LOCK, _ITEMS = threading.Lock(), {}


os.register_at_fork(after_in_child=_after_fork)


def store_is_empty(directory=None):
    """Whether the store of compiled kernels holds no kernel (a machine's first build)."""
    from ltdmodel.codegen import library
    from ltdmodel.config import cache_dir

    store = (Path(directory) if directory else cache_dir()) / library.KERNEL_STORE
    return not store.is_dir() or not any(store.glob("*.o"))


def start(model, compiler="gcc", directory=None):
    """Compile the kernels of ``model``'s fused program that the store does not have, in
    the background, the largest first; returns how many were queued.  Written with the
    kernel flags this machine's probe chooses first (:func:`ltdmodel.codegen.kernels.
    likely_vector_flags`) while the probe may still run: if it chooses others, the
    thread compiles nothing (the kernels would be another build's)."""
    from ltdmodel.codegen import kernels, library

    if not library.compiler_available(compiler):
        return 0
    # the probe known, or running on its own thread (whose C is written): the thread below
    # then only waits for it, never calls CasADi
    kernels.prefetch_vector_flags(compiler)
    vec = kernels.likely_vector_flags(compiler)
    fp = library.fused_program(model, compiler, key="ahead", vector_flags=vec[0])
    flags = (*library.GROUPED_FLAGS, *vec[0])
    store = (Path(directory) if directory else library.cache_dir()) / library.KERNEL_STORE
    jobs = []
    for fname, text in sorted(fp.files.items(), key=lambda ft: -len(ft[1])):
        kind = fp.kinds[fname]
        if kind == "dispatch":
            continue
        own = library.level_flags(flags, kind)
        stored = library.stored_kernel(store, fname, text, own, compiler)
        with _LOCK:
            if stored in _ITEMS or stored.exists():
                continue
            _ITEMS[stored] = ["pending", threading.Event()]
        jobs.append((stored, fname, text, own))
    if jobs:
        threading.Thread(target=_work, args=(compiler, vec, store, jobs),
                         name="ltdmodel-ahead", daemon=True).start()
    return len(jobs)


def from_small_train(proxy, directory=None):
    """On an empty store of compiled kernels (a machine's first build), the kernels of
    the small train ``proxy()`` compiled ahead (:func:`start`); returns how many were
    queued.  A build calls it before it builds its own train."""
    if proxy is None or not store_is_empty(directory):
        return 0
    from ltdmodel.compiler import compile as compile_model

    return start(compile_model(proxy()), directory=directory)


def claim(stored):
    """For a build about to compile the kernel ``stored``: the event to wait for if it is
    being compiled ahead now; else None (one still queued is then the build's: the thread
    skips it)."""
    with _LOCK:
        item = _ITEMS.get(stored)
        if item is None:
            return None
        if item[0] == "pending":
            item[0] = "claimed"
            return None
        return item[1] if item[0] == "running" else None


def _work(compiler, vec, store, jobs):
    """The thread: ``jobs`` compiled in turn into the store, unless the probe chose other
    flags than ``vec``; a kernel gcc fails on is left out of the store (the build compiles
    it and reports the error)."""
    from ltdmodel.codegen import kernels, library

    same = kernels.vector_flags(compiler) == vec  # waits for the probe if it runs
    tmp = None
    try:
        store.mkdir(parents=True, exist_ok=True)
        tmp = tempfile.mkdtemp(dir=store.parent, prefix="ahead-")
    except OSError:
        same = False
    try:
        for stored, fname, text, own in jobs:
            with _LOCK:
                item = _ITEMS.get(stored)
                if item is None or item[0] != "pending":
                    continue
                item[0] = "running" if same else "done"
            if same:
                src = Path(tmp) / fname
                try:
                    src.write_text(text)
                    library.store_compiled(compiler, own, [str(src)], None,
                                           {str(src.with_suffix(".o")): stored}, store,
                                           tag=" (ahead)")
                except (OSError, library.CompileFailed):
                    pass
            with _LOCK:
                item[0] = "done"
            item[1].set()
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
