"""The whole-model cache: a build's result kept on disk and loaded instead of rebuilt.

A run of a train builds the train's expressions in Python, runs the compile passes, and
finds its compiled library by a key of the grouped DAE: about 2.4 s at 212
vehicles on a quiet machine, almost all of it per instance (docs/architecture.md, "The build
by phase").  This cache keeps what the run needs of that build, keyed by everything the
build depends on, and on the next run loads it instead:

* the :class:`~ltdmodel.compiler.model.Model`'s names, start values, nominal values,
  parameters (values, units, bounds), its constraints as a serialised function of ``p``,
  its solver defaults, and the key of its compiled library (which must still be on disk);
* its symbolic DAE (the SX of x, z, p, t, ode, alg and the observables) as one serialised
  Function in a file of its own, read only when something asks for an expression (the
  outputs of a run, ``model.dae()``): a run's integration needs only the compiled
  library;
* ``extra``: plain data the caller keeps with it (the component library's record of a
  train, ``components.train.record``).

It is a cache of a build's result, not a faster build: a miss builds as before.  The key
(:func:`key`) is a hash of every source and data file of ``ltdmodel`` and of the packages
the caller names (the component library, the studies), of Python's, CasADi's and numpy's
versions, of :data:`FORMAT`, of the kernels' flags on this machine
(``ltdmodel.codegen.kernels.vector_flags``), and of the caller's ``inputs`` (the build's
arguments and the bytes of its input files).  Files: ``<key>.pkl`` and ``<key>.sx`` in
:func:`ltdmodel.config.model_cache_dir`, the ``MODEL_CACHE_ENTRIES`` most recently used
kept; a file that cannot be read is removed with a warning and the build runs again.
``LTDMODEL_MODEL_CACHE=0`` turns it off.
"""

import hashlib
import os
import pickle
import platform
import warnings
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

import ltdmodel
from ltdmodel.codegen import library
from ltdmodel.codegen.kernels import vector_flags
from ltdmodel.compiler.assemble import VarInfo
from ltdmodel.compiler.model import Model
from ltdmodel.config import MODEL_CACHE_ENTRIES, MODEL_CACHE_SOURCES, model_cache_dir
from ltdmodel.errors import ModelError
from ltdmodel.files import evict_least_recent, write_atomic
from ltdmodel.modelling import constraints
from ltdmodel.modelling.component import Parameter

#: version of the files' layout, part of the key
FORMAT = 2

#: counters for tests and benchmarks: entries loaded, saved, rebuilt after a bad file
stats = {"hits": 0, "saves": 0, "bad_files": 0}


@cache
def tree_digest(folder):
    """A hash of the source and data files (``MODEL_CACHE_SOURCES``) under ``folder``,
    their relative paths and contents; once per process and folder (what the process
    imported is what it builds: ``tree_digest.cache_clear()`` forgets it)."""
    h = hashlib.sha256()
    root = Path(folder)
    files = []
    for top, dirs, names in os.walk(root):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        files += [Path(top) / n for n in names if Path(n).suffix in MODEL_CACHE_SOURCES]
    for f in sorted(files):
        h.update(str(f.relative_to(root)).encode() + b"\0")
        h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def source_digest(packages=()):
    """A hash of every source and data file of ``ltdmodel`` and of the ``packages``
    (imported modules of packages: their folders, recursively; :func:`tree_digest`)."""
    folders = [Path(ltdmodel.__file__).parent] + [Path(m.__file__).parent for m in packages]
    return hashlib.sha256("".join(tree_digest(str(f)) for f in folders).encode()).hexdigest()


def key(inputs, packages=()):
    """The cache key of a build from ``inputs`` (anything with a deterministic ``repr``:
    the build's arguments and the bytes of its files) with the sources of ``ltdmodel``
    and ``packages`` (:func:`source_digest`)."""
    h = hashlib.sha256(source_digest(packages).encode())
    # the kernels' flags on this machine: the saved library key was made with them
    h.update(repr((FORMAT, platform.python_version(), ca.__version__, np.__version__,
                   vector_flags(), inputs)).encode())
    return h.hexdigest()[:32]


def _paths(k, directory=None):
    folder = Path(directory) if directory else model_cache_dir()
    return folder / f"{k}.pkl", folder / f"{k}.sx"


def save(k, model, extra=None, directory=None):
    """Keep ``model`` (compiled, its library built) and ``extra`` under key ``k``."""
    symbolic = ca.Function("model", [model.x, model.z, model.p, model.t],
                           [model.ode, model.alg, model.observables]).serialize().encode()
    entry = {
        "format": FORMAT, "name": model.name, "library": library.grouped_key(model),
        "symbolic_bytes": len(symbolic),
        "state_names": model.state_names, "state_start": model.state_start,
        "state_nominal": model.state_nominal, "alg_names": model.alg_names,
        "alg_start": model.alg_start, "alg_labels": model.alg_labels,
        "parameters": [(q.name, q.value, q.unit, q.description, q.lower, q.upper,
                        q.lower_open) for q in model.parameters],
        "parameter_names": model.parameter_names,
        "observable_names": model.observable_names,
        "info": {n: (v.unit, v.description, v.kind) for n, v in model.info.items()},
        "n_equations_flat": model.n_equations_flat,
        "constraints": constraints.saved(model) if model.constraints else None,
        "solver_defaults": model.solver_defaults,
        "extra": extra,
    }
    pkl, sx = _paths(k, directory)
    write_atomic(sx, symbolic)
    write_atomic(pkl, pickle.dumps(entry, protocol=pickle.HIGHEST_PROTOCOL))  # the marker, last
    stats["saves"] += 1
    # a hit touches its entry: the least recently used go
    evict_least_recent(pkl.parent, "*.pkl", MODEL_CACHE_ENTRIES, suffixes=(".sx",))


def _bad(k, directory, why):
    """Remove the entry ``k`` with a warning that says why and that it is rebuilt."""
    for path in _paths(k, directory):
        path.unlink(missing_ok=True)
    stats["bad_files"] += 1
    warnings.warn(f"model cache: {why}; removed, the model is built again",
                  RuntimeWarning, stacklevel=3)


def load(k, rebuild=None, directory=None):
    """``(model, extra)`` kept under key ``k``, or None (no entry, its library no longer
    on disk, or a file that cannot be read: then removed with a warning).  ``rebuild()``,
    if given, builds the model afresh (a compiled Model): used if the symbolic file turns
    out unreadable when first needed."""
    pkl, sx = _paths(k, directory)
    if not pkl.exists():
        return None
    try:
        entry = pickle.loads(pkl.read_bytes())
        if entry.get("format") != FORMAT:
            raise ValueError(f"format {entry.get('format')!r}, not {FORMAT}")
        if not sx.exists() or sx.stat().st_size != entry["symbolic_bytes"]:
            raise ValueError(f"{sx.name} is missing or of the wrong size")
    except Exception as err:  # noqa: BLE001 - any unreadable file is a miss, said so
        _bad(k, directory, f"cannot read {pkl} ({type(err).__name__}: {err})")
        return None
    if not library.library_path(entry["library"]).exists():
        return None  # the compiled library was removed: build (and compile) again
    model = _restored(entry, _symbolic(k, sx, directory, rebuild))
    stats["hits"] += 1
    os.utime(pkl)  # the most recently used: kept longest
    return model, entry["extra"]


def _symbolic(k, sx, directory, rebuild):
    """The loader of a restored model's SX (read on first use)."""
    def load_sx():
        try:
            f = ca.Function.deserialize(sx.read_bytes().decode())
            x, z, p, t = f.sx_in()
            ode, alg, observables = f.call([x, z, p, t])
        except Exception as err:  # noqa: BLE001 - any unreadable file, said so
            if rebuild is None:
                why = str(err).strip().splitlines()[-1][:200]  # CasADi's own reason
                raise ModelError(f"model cache: cannot read {sx} ({why}); delete it (or "
                                 "set LTDMODEL_MODEL_CACHE=0) and run again") from None
            _bad(k, directory, f"cannot read {sx} ({type(err).__name__})")
            fresh = rebuild()
            x, z, p, t = fresh.x, fresh.z, fresh.p, fresh.t
            ode, alg, observables = fresh.ode, fresh.alg, fresh.observables
        return {"x": x, "z": z, "p": p, "t": t, "ode": ode, "alg": alg,
                "observables": observables}

    return load_sx


def _no_grouping(name):
    def grouped():
        raise ModelError(f"model '{name}' was loaded from the model cache, which keeps "
                         "its compiled simulation library only: for other codegen options "
                         "or compiled sensitivities, build it from its Train (or run with "
                         "LTDMODEL_MODEL_CACHE=0)")
    return grouped


def _restored(entry, symbolic):
    """The Model of a cache entry (its SX loaded by ``symbolic`` on first use)."""
    params = [Parameter(n, None, v, u, d, lo, hi, None, lo_open)
              for n, v, u, d, lo, hi, lo_open in entry["parameters"]]
    model = Model(
        name=entry["name"], x=None, z=None, p=None, t=None, ode=None, alg=None,
        state_names=entry["state_names"], state_start=entry["state_start"],
        state_nominal=entry["state_nominal"], alg_names=entry["alg_names"],
        alg_start=entry["alg_start"], alg_labels=entry["alg_labels"], parameters=params,
        parameter_names=entry["parameter_names"],
        observable_names=entry["observable_names"], observables=None,
        info={n: VarInfo(n, *v) for n, v in entry["info"].items()},
        n_equations_flat=entry["n_equations_flat"],
        solver_defaults=entry["solver_defaults"], grouped=_no_grouping(entry["name"]),
        symbolic=symbolic)
    if entry["constraints"]:
        constraints.restore(model, entry["constraints"])
    library.restore_key(model, entry["library"])
    model.function("start-residual", lambda: _start_residual(model, entry["library"]))
    return model


def _start_residual(model, key):
    """``F(x, z, p, t) -> (ode, alg)`` from the compiled library of ``key`` (its daeF is
    the scaled residual): for the check of a start without the SX."""
    daeF = ca.external("daeF", str(library.library_path(key)))
    x, z = ca.MX.sym("x", model.nx), ca.MX.sym("z", model.nz)
    p, t = ca.MX.sym("p", model.np), ca.MX.sym("t")
    nom = ca.DM(model.state_nominal)
    ode, alg = daeF(t, x / nom, z, p, ca.MX(0, 1))
    return ca.Function("start_residual", [x, z, p, t], [ode * nom, alg],
                       ["x", "z", "p", "t"], ["ode", "alg"])
