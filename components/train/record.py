"""What a run reads of a Train, as plain data: the run path's side of the model cache.

A study's run (``ltd run full-braking``) needs the compiled model and, after the
integration, a few facts about the train: its vehicles' kinds and wagon numbers, its
couplings' and brakes' names, the charged pipe pressure, the brake commands.  A
:class:`TrainRecord` holds exactly these, with the Train's names for them, and no symbol:
on a warm run (:func:`built`) it is loaded from the whole-model cache
(:mod:`ltdmodel.codegen.model_cache`) with the model, and the Train is not built at all.
On a miss the Train is built and compiled as before, and its record is what the run gets
too, so a run reads the same whether it hit the cache or not.  Anything that needs the
train's symbols (sensitivities, optimisation, fitting, an equilibrium start for new
parameter values) builds the Train itself: a record has none to give.
"""

import time
from collections import namedtuple
from dataclasses import dataclass

import ltdmodel.components

import ltdmodel as ltd
from ltdmodel.codegen import ahead, library, model_cache
from ltdmodel.codegen.kernels import prefetch_vector_flags
from ltdmodel.config import codegen_enabled, model_cache_enabled
from ltdmodel.modelling.collection import collection_paused

#: a named part of the train (a brake, a coupling): its name in the model
Part = namedtuple("Part", "name")
#: the brake settings a run reads: the charged pipe pressure (Pa)
BrakeSettings = namedtuple("BrakeSettings", "pipe_pressure")


@dataclass(frozen=True)
class TrainRecord:
    """The plain data of a Train that a run of it reads (the Train's attribute names)."""

    name: str
    kinds: tuple  # per vehicle, head first: "locomotive", "wagon", ...
    wagon_number: tuple  # per vehicle: 1-based wagon number, or None
    couplings: tuple  # Part per coupling, head first
    brakes: tuple  # Part per wagon brake, head first
    brake_data: BrakeSettings
    brake_commands: tuple  # the BrakeCommand schedule, or ()
    brake_model: str
    length: float  # m, over the couplers
    description: str  # Train.describe()

    @classmethod
    def of(cls, train):
        return cls(train.name, tuple(train.kinds), tuple(train.wagon_number),
                   tuple(Part(c.name) for c in train.couplings),
                   tuple(Part(b.name) for b in train.brakes),
                   BrakeSettings(train.brake_data.pipe_pressure),
                   tuple(train.brake_commands or ()), train.brake_model, train.length,
                   train.describe())

    @property
    def n_vehicles(self):
        return len(self.kinds)

    def coupling_force_names(self):
        """``cpl{k}.f`` for every coupling, head first (tension positive, N)."""
        return [f"{c.name}.f" for c in self.couplings]

    def describe(self):
        return self.description


def built(inputs, build, packages=(), proxy=None):
    """``(record, model, build_s)`` of the train ``build()`` makes from ``inputs``: from
    the whole-model cache when it holds this build (same ``inputs``, same sources of
    ltdmodel, the component library and ``packages``, same versions), else built,
    compiled, its library compiled, and kept.  ``inputs``: everything the train depends
    on besides the sources (the build's arguments, the bytes of its input files).
    ``build_s``: the time this took (s).  The cache is used only where the compiled
    library is (``LTDMODEL_CODEGEN`` not "0", a C compiler) and unless
    ``LTDMODEL_MODEL_CACHE=0``.  ``proxy``: a function making a small train of the same
    vehicles, whose kernels are compiled ahead on a machine's first build (an empty store
    of compiled kernels: :mod:`ltdmodel.codegen.ahead`)."""
    tb = time.perf_counter()
    compiled = codegen_enabled() and library.compiler_available()
    use = model_cache_enabled() and compiled
    if use:
        k = model_cache.key(inputs, (ltdmodel.components, *packages))
        hit = model_cache.load(k, rebuild=lambda: ltd.compile(build()))
        if hit is not None:
            model, record = hit
            return record, model, time.perf_counter() - tb
    prefetch_vector_flags()  # a cold cache: the compiler's probe beside the train's build
    with collection_paused():  # nothing a build makes is garbage (modelling.collection)
        if compiled:  # a first build: its kernels compiled ahead as the train is built
            ahead.from_small_train(proxy)
        train = build()
        model = ltd.compile(train)
        record = TrainRecord.of(train)
        if use:
            f, _ = library.grouped_dae_function(model)
            if f is not None:  # only a model whose library is on disk is kept
                model_cache.save(k, model, record)
    return record, model, time.perf_counter() - tb
