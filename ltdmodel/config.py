"""Every default of the framework and every environment variable it reads, in one place.

The modules that use a value import it from here (and keep its old module-level name
where users read it, e.g. ``ltdmodel.solvers.simulate.DEFAULTS``); a value that is the
component library's (the validated train tolerances, ``components.train.spec.TOLERANCES``)
stays there.

Environment variables:

* ``LTDMODEL_CODEGEN``: "0" forces CasADi's virtual machine instead of compiled C
  (:func:`codegen_enabled`);
* ``LTDMODEL_CACHE``: the folder of compiled libraries (:func:`cache_dir`; default
  ``~/.cache/ltdmodel``);
* ``LTDMODEL_MODEL_CACHE``: "0" turns the whole-model cache of the run path off
  (:func:`model_cache_enabled`; default :data:`MODEL_CACHE`);
* ``LTDMODEL_PROGRAM_CACHE``: "0" turns the disk cache of the outputs' numpy programs off
  (:func:`program_cache_enabled`; default :data:`OUTPUT_PROGRAM_CACHE`);
* ``LTDMODEL_CSV_WRITER``: "arrow", "python" or "auto", how ``Result.to_csv`` writes its
  numbers (:func:`csv_writer`; default :data:`CSV_WRITER`).
* ``LTDMODEL_THREADS``: the threads of a compiled residual and Jacobian call (the fused
  program of ``ltdmodel.codegen.fused``: the calling thread and at most one worker;
  :func:`threads`; default 2 if the process may run on two or more CPUs, else 1).  A
  run-time setting, not part of a library or its key; sweep workers run with 1 (two
  workers already fill two cores), sensitivity libraries have no fused program.
"""

import os
from pathlib import Path

# ---- integration (ltdmodel.solvers.simulate) ---------------------------------------------
#: IDAS options of simulate() unless given
SOLVER_DEFAULTS = {
    "reltol": 1e-6,
    "abstol": 1e-8,
    "max_num_steps": 100_000,
    "linear_solver": "csparse",
}
#: IDAS's first step as a fraction of the time span ``t[-1] - t[0]`` (option ``step0``
#: overrides it): 1e-4 s for the 100 s brake, what IDAS chose by itself on that study's
#: 0.1 s grid, so the documented results are those of this rule
STEP0_FRACTION = 1e-6

# ---- sensitivities (ltdmodel.solvers.sensitivity) -----------------------------------------
#: IDAS options added to SOLVER_DEFAULTS for sensitivities: quadratures (the KS integrand
#: is peaked) in the error test, and a checkpoint every 100 steps instead of CasADi's 20
#: (measured slightly faster on a 200-mass chain)
SENSITIVITY_DEFAULTS = {"quad_err_con": True, "steps_per_checkpoint": 100}
#: a SmoothMax whose mean exp(rho (y - c)) falls below this is rerun with its reference c
#: at the KS value found: below it the backward states that carry its gradient fall under
#: IDAS's absolute tolerance (measured: a reference c ten times the true maximum, mean
#: ~1e-39, gave a 4-wagon train's adjoint 55 backward steps and gradients of the wrong
#: sign; c at the maximum, 3,261 steps and the forward sensitivities' values to 3e-6)
KS_MEAN_MIN = 1e-12
#: the adjoint of a SmoothMax is seeded by 1/Q (Q its quadrature's expected value, from the
#: reference simulation); a run whose Q is more than this many times smaller is rerun seeded
#: by its own Q (measured on a 1+20+1+20 train: Q = 0.002 with a seed for Q = 1 gave 118
#: backward steps and a zero gradient, seeded by 1/Q 4,464 steps and the forward values)
KS_SEED_RATIO = 10.0
#: an adjoint run of a SmoothMax with fewer backward steps than this fraction of its forward
#: steps stepped over the KS integrand's peak: it is rerun with a checkpoint every
#: RETRY_STEPS_PER_CHECKPOINT steps, and flagged if still below (stats["adjoint_resolved"]
#: False, a logged warning).  Resolved runs took 0.47 to 1.2 times the forward steps, runs
#: that stepped over the peak 0.008 to 0.09
ADJOINT_STEP_FRACTION = 0.25
#: steps per checkpoint of that rerun: the backward run stops at every checkpoint, so it
#: cannot step over what 10 forward steps resolved (an 8-vehicle train at reltol 1e-4 /
#: abstol 1e-5: 19 backward steps and a gradient of 1e-26 with 100 per checkpoint, 1,044
#: steps and the forward gradient within 1 % with 10)
RETRY_STEPS_PER_CHECKPOINT = 10
#: two peaks of a Maximum (sensitivities' true maximum over time and signals) closer than
#: this fraction of the maximum make its derivative one-sided: a change of a parameter
#: by about that much can hand the maximum to the other peak (a kink of the maximum), and
#: a central difference over such a step measures the secant across it
PEAK_TIE_TOLERANCE = 0.01
#: the sensitivities of a Maximum (its maximising signal's Final at t*) run at reltol and
#: abstol times this, and t* is located on a plain run at the same tolerances.  At a
#: stick-slip peak the derivative of the force varies fast with time (on the sample
#: consist d ln F / d ln h1 falls by 0.9 per ms), and the adjoint there is limited by the
#: forward run's states, not by its backward tolerances: at reltol 1e-6 it was 7 % (h1) to
#: 25 % (ramp_rate) off forward sensitivities however it was seeded or checkpointed; at
#: 1e-8, with t* of a 1e-8 run, both methods agree to 1e-4 (with t* of the 1e-6 run the
#: 10 us between the two runs' peaks cost 1 to 3.5 %; docs/optimisation.md)
MAXIMUM_TOLERANCE_FACTOR = 0.01
#: the tightest reltol that factor makes (IDAS near round-off is not more accurate)
MAXIMUM_RELTOL_MIN = 1e-10
#: the tightened runs of a Maximum get this many times the step budget (max_num_steps)
MAXIMUM_STEP_BUDGET_FACTOR = 10
#: output times over the two grid intervals around a Maximum's largest sample, where the
#: run is restarted to locate the maximum between grid points (200 per interval: 0.05 ms
#: on the 10 ms grid of ``ltd sensitivity``)
PEAK_REFINE_POINTS = 401
#: relative step of the central differences of a start that is a function of the
#: parameters (sensitivities(initial=callable), e.g. a train's equilibrium start)
START_STEP = 1e-6

# ---- component templates (ltdmodel.modelling.templates) ---------------------------------
#: expression templates kept (one per function and static key, most recent last): a train
#: has a few (a gear law per coupling type, a brake cylinder, a pipe law per device count);
#: a sweep over many table shapes builds each once per this many
TEMPLATE_CACHE_SIZE = 256

# ---- compiled code (ltdmodel.codegen) -----------------------------------------------------
#: compiler flags of the grouped layout
GROUPED_FLAGS = ("-O2", "-fno-semantic-interposition")
#: compiler flags of the CasADi-generated part of a sensitivity library (the kernels keep
#: GROUPED_FLAGS): its derivative functions are several MB of C
SENSITIVITY_FLAGS = ("-O1",)
#: default compiler flags of the flat layout: -O1 compiles ~2x faster than -O2 and runs
#: within ~5 %
FLAGS = ("-O1",)
#: flags of the kernels' object file on top of the library's (none changes a value)
KERNEL_FLAGS = ("-ffp-contract=off", "-fno-math-errno", "-fno-trapping-math",
                "-fopenmp-simd")
#: default largest number of SX instructions per generated C function
CHUNK = 20_000
#: microseconds a thread of the fused program spins waiting for the other (a barrier, the
#: worker for its next call) before it blocks: IDAS's work between two residual calls (the
#: linear solves) is a few tens of microseconds at 212 vehicles
THREAD_SPIN_US = 50

# ---- the whole-model cache (ltdmodel.codegen.model_cache) ---------------------------------
#: ``ltd run`` of the simulated studies (and ``ltd simulate``) load a build they made before
#: (the compiled model and the train's plain data) instead of building it again, keyed by
#: a hash of the sources, the versions and the build's inputs; ``LTDMODEL_MODEL_CACHE=0``
#: (or False here) always builds
MODEL_CACHE = True
#: the folder of those files, inside :func:`cache_dir`
MODEL_CACHE_FOLDER = "models"
#: entries kept (the most recently used): each is ~17 MB at 212 vehicles, and every edit
#: of a source file makes a new one
MODEL_CACHE_ENTRIES = 12
#: the files of the source tree hashed into the model cache's key, by suffix: the code,
#: the catalogue, the consists and routes
MODEL_CACHE_SOURCES = (".py", ".toml", ".csv", ".json")

# ---- outputs (ltdmodel.solvers.outputs) --------------------------------------------------
#: bytes of one chunk of output times when named quantities are computed from a Result's
#: states by numpy (ltdmodel.solvers.vectorised): the selection's work rows, its
#: expressions and the names asked for, 8 bytes a value: the chunk's memory, whatever the
#: length of the run (30 vehicles' summary: about 6,500 times a chunk)
OUTPUT_CHUNK_BYTES = 24 * 2**20
#: the fewest output times of an evaluation that numpy takes (fewer: the VM): building
#: the numpy program costs about 30 us an instruction, the VM ~8 ns an instruction and
#: time more than numpy (212 vehicles, 102,460 instructions: 3.6 s to build, the VM's
#: whole evaluation of a 30 s run's 601 times 1.6 s, measured at a load of ~6)
OUTPUT_NUMPY_MIN_TIMES = 4000
#: output times of each evaluation checked against CasADi's virtual machine (bit for bit)
#: before the numpy program's values are used
OUTPUT_VERIFY_TIMES = 8
#: output times per chunk in the virtual machine (a selection numpy does not cover):
#: building CasADi's map of a selection costs about 0.75 ms per time mapped (212
#: vehicles: 0.77 s for 1,024 times, 0.03 s for 64): small chunks
OUTPUT_CHUNK = 128
#: VM chunks evaluated at once, each in a worker thread (CasADi releases the GIL)
OUTPUT_THREADS = 2
#: rows of a CSV made into text at once (``Result.to_csv``): as Python floats and strings a
#: value takes ~100 bytes, so 1,024 rows of 88 columns ~9 MB
CSV_ROWS = 1024
#: how ``Result.to_csv`` makes its numbers' text: "arrow" (pyarrow's CSV writer, in C: the
#: shortest text that reads back to the same double, ~3x faster than "python" on a run's
#: two million numbers), "python" (Python's ``repr`` of each number, the text of the csv
#: module), "auto": "arrow" where pyarrow is installed (the ``tables`` extra), else "python"
CSV_WRITER = "auto"
CSV_WRITERS = ("auto", "arrow", "python")
#: processes that make a run's CSV text and its figures at once (this one and forked
#: children, ltdmodel.solvers.forked; 1: all here), while a core is idle
#: (``forked.default_workers``)
OUTPUT_WORKERS = 2
#: cores: the machine's idle time during the run's integration (Linux /proc/stat, since
#: ``forked.mark_idle``; else the load average) at or above which a second process is
#: used: the run's own process keeps one core busy, and matplotlib's import (~0.5 s of CPU
#: on the other while a short run integrates) part of the second
IDLE_CORE = 0.3
#: selection functions (the expressions of a list of names) kept per model, most recent
OUTPUT_FUNCTIONS = 32
#: the numpy programs of selections kept on disk, by a hash of the selection's Function
#: (its instructions after merging repeats, an .npz of ~0.4 MB for a 30-vehicle summary):
#: merging the repeats and reading the instructions took ~0.16 s of that summary's
#: post-processing in every run, loading the file ~0.03 s; ``LTDMODEL_PROGRAM_CACHE=0`` (or
#: False here) always builds
OUTPUT_PROGRAM_CACHE = True
#: the folder of those files, inside :func:`cache_dir`, and the files kept (most recently
#: used)
OUTPUT_PROGRAM_FOLDER = "programs"
OUTPUT_PROGRAM_ENTRIES = 32
#: names written together when ``Result.to_npz`` streams its arrays into the file
NPZ_NAMES_PER_PASS = 64

# ---- command line (ltdmodel.cli) ----------------------------------------------------------
#: the most output times ``--t-end / --dt`` may ask for (each holds every variable)
MAX_OUTPUT_TIMES = 10**7


def codegen_enabled():
    """False when ``LTDMODEL_CODEGEN`` is "0" (the virtual machine forced), else True."""
    return os.environ.get("LTDMODEL_CODEGEN", "") != "0"


def csv_writer():
    """``LTDMODEL_CSV_WRITER`` if set, else :data:`CSV_WRITER` (one of CSV_WRITERS; the
    reader, ``Result.to_csv``, checks it)."""
    return os.environ.get("LTDMODEL_CSV_WRITER", "") or CSV_WRITER


def threads():
    """The threads of a fused residual or Jacobian call: ``LTDMODEL_THREADS`` (a whole
    number >= 1; more than 2 runs 2), else 2 if this process may run on two or more CPUs,
    else 1."""
    value = os.environ.get("LTDMODEL_THREADS", "").strip()
    if value:
        if not value.isdigit() or int(value) < 1:
            from ltdmodel.errors import ModelError

            raise ModelError(f"LTDMODEL_THREADS must be a whole number >= 1, got {value!r}")
        return int(value)
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    return 2 if cpus >= 2 else 1


def cache_dir():
    """Directory of the compiled libraries (``$LTDMODEL_CACHE`` or ``~/.cache/ltdmodel``)."""
    return Path(os.environ.get("LTDMODEL_CACHE") or Path.home() / ".cache" / "ltdmodel")


def model_cache_enabled():
    """:data:`MODEL_CACHE`, unless ``LTDMODEL_MODEL_CACHE`` is "0" (off) or "1" (on)."""
    value = os.environ.get("LTDMODEL_MODEL_CACHE", "")
    return {"0": False, "1": True}.get(value, MODEL_CACHE)


def program_cache_enabled():
    """:data:`OUTPUT_PROGRAM_CACHE`, unless ``LTDMODEL_PROGRAM_CACHE`` is "0" (off) or "1"
    (on)."""
    value = os.environ.get("LTDMODEL_PROGRAM_CACHE", "")
    return {"0": False, "1": True}.get(value, OUTPUT_PROGRAM_CACHE)


def program_cache_dir():
    """Directory of the outputs' numpy programs: OUTPUT_PROGRAM_FOLDER in :func:`cache_dir`."""
    return cache_dir() / OUTPUT_PROGRAM_FOLDER


def model_cache_dir():
    """Directory of the whole-model cache: ``models/`` in :func:`cache_dir`."""
    return cache_dir() / MODEL_CACHE_FOLDER
