"""Run any consist file and produce the standard outputs (``ltd simulate``).

:func:`run_consist` reads a consist (with its catalogue, route and schedule), builds the
train (by default from static equilibrium: ``start = "equilibrium"``), integrates it with
the validated train tolerances (components.train.spec.TOLERANCES) and returns the train, the
Result and a JSON-able summary (components.train.outputs: the largest draft and buff forces
with coupling, time and position, None where there is none; warnings).  :func:`plots`
draws the figures a person reads (FIGURES): the force envelope along the train, a
coupler-force heat map over time and position, speeds, brake-pipe and cylinder pressures
and the energy balance; a figure that fails is a warning in the summary, so that drawing
can never lose a finished run.
"""

import functools
import threading
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from ltdmodel.components.data import catalogue as cat
from ltdmodel.components.data.consist import load_consist, load_route
from ltdmodel.components.data.record import read_record
from ltdmodel.components.train.energy import energy_MJ, energy_output_names
from ltdmodel.components.train.lateral import lateral_peaks, lateral_summary
from ltdmodel.components.train.outputs import (
    Reduction,
    brake_timing,
    force_extremes,
    run_warnings,
    series,
    state_rows,
)
from ltdmodel.components.train.spec import CALIBRATED_LAW, PARAMETERS, TOLERANCES
from ltdmodel.components.train.train import INDIVIDUAL, Train  # noqa: F401 - for ltd sweep

import ltdmodel as ltd
from ltdmodel.codegen.kernels import prefetch_vector_flags
from ltdmodel.errors import ModelError
from ltdmodel.solvers.forked import default_workers, in_forks, mark_idle
from ltdmodel.solvers.timing import run_times


def consist_train(path, *, route=None, catalogue=None, start=None, brake=None,
                  individual=(), replay=None):
    """The Train of the consist file ``path`` (arguments as :func:`run_consist`;
    ``individual``: Train ``individual=``, on top of the consist's own; ``replay``: a
    components.data.record.Record the head follows, Train ``replay=``)."""
    base = cat.load_catalogue(catalogue) if catalogue is not None else None
    spec = load_consist(path, catalogue=base)
    kw = spec.train_kwargs()
    ignored = []
    if brake is not None:
        kw["brake"] = brake
    if kw.get("brake") == "pneumatic" and brake is not None:
        # the file's keys of the calibrated pipe law do not apply to the brake asked for
        ignored = sorted(k for k in kw["params"]
                         if k in PARAMETERS and PARAMETERS[k].when in CALIBRATED_LAW)
        kw["params"] = {k: v for k, v in kw["params"].items() if k not in ignored}
    if base is not None and "catalogue" not in kw:
        kw["catalogue"] = base
    if route is not None:
        kw["track"] = load_route(route)
    kw["start"] = start or spec.start or "equilibrium"
    if individual:
        kw["individual"] = tuple(dict.fromkeys((*kw.get("individual", ()), *individual)))
    if replay is not None:
        kw["replay"] = replay
    train = Train(kw.pop("name"), kw.pop("vehicles"), **kw)
    train.ignored_parameters = ignored
    return train


def ignored_warnings(train):
    """The warning of a consist's calibrated-brake keys left out by --brake pneumatic."""
    if not getattr(train, "ignored_parameters", None):
        return []
    return ["brake: the pneumatic brake leaves out the consist's calibrated-brake "
            "parameters " + ", ".join(train.ignored_parameters)]


#: s: the run's length unless given (a replay: its record's)
T_END = 100.0


def run_consist(path, *, t_end=None, dt=0.05, route=None, catalogue=None, start=None,
                progress=None, brake=None, replay=None, figures=False, **options):
    """Simulate the consist file ``path`` for ``t_end`` s (output every ``dt`` s).

    route: a route file overriding the consist's; catalogue: a catalogue folder overlaid
    on the built-in one (the consist's own ``catalogue`` key is overlaid on top of it);
    start: "equilibrium" (default, unless the consist says otherwise) or "slack";
    brake: "calibrated" or "pneumatic" over the consist's [brake] model (the file's keys of
    the calibrated pipe law are then left out, and a warning says which);
    replay: a CSV file of the head's recorded speed or position (components.data.record):
    the head follows it (components.vehicles.replay), the run lasts the record (``t_end``
    None) or ``t_end`` within it; t_end: default T_END without a replay;
    figures: the caller will draw the figures (:func:`plots`): matplotlib is imported
    while the train integrates (:func:`preload_figures`);
    options: IDAS options over the train tolerances (and ``keep_integrator``,
    ltdmodel.solvers.simulate: False unless given).  Returns (train, result, summary);
    the summary's run times (ltdmodel.solvers.timing) count the summary as post-processing,
    and a caller that writes files or figures adds its own (``ltd simulate`` does)."""
    tb = _time.perf_counter()
    prefetch_vector_flags()  # a cold cache: the compiler's probe beside the train's build
    record = None if replay is None else read_record(replay)
    t_end = replay_end(record, t_end)
    train = consist_train(path, route=route, catalogue=catalogue, start=start, brake=brake,
                          replay=record)
    build = _time.perf_counter() - tb
    if figures:
        preload_figures()
    mark_idle()  # how idle the machine is while this integrates: forked.default_workers
    # one run: its integrator (and CasADi's output pattern, the trajectory's size) is freed
    # before the outputs, not carried through the summary, the CSV and the figures
    res = train.simulate(t_end, dt=dt, progress=progress,
                         **{"keep_integrator": False, **options})
    tp = _time.perf_counter()
    summary = summarise(train, res)
    summary["warnings"] += ignored_warnings(train)
    if record is not None:
        summary.update(replay_summary(res, replay))
    build += res.compile_time
    summary.update({"consist": str(path), "start": train.start, "compile_time_s": build})
    summary.update(run_times(build, res.wall_time, _time.perf_counter() - tp,
                             _time.perf_counter() - tb))
    return train, res, summary


def replay_end(record, t_end):
    """The run's end time (s): ``t_end``, by default T_END or the record's duration; a
    ModelError for a ``t_end`` beyond the record (its end would be extrapolated)."""
    if record is None:
        return T_END if t_end is None else t_end
    if t_end is None:
        return record.duration
    if t_end > record.duration * (1 + 1e-9):
        raise ModelError(f"--replay {record.file}: the record ends at {record.duration:g} s, "
                         f"before the end of the run (--t-end {t_end:g} s)")
    return t_end


def replay_summary(res, path):
    """The replay's keys of the summary: the record, and the largest servo force (kN: what
    the head needed beyond its modelled forces) and tracking error (m)."""
    return {"replay": str(path),
            "replay_max_force_kN": float(np.abs(res["replay.force"]).max() / 1e3),
            "replay_max_error_m": float(np.abs(res["replay.error"]).max())}


def summarise(train, res):
    """The standard outputs of a run as a JSON-able dict (components.train.outputs)."""
    n = train.n_vehicles
    speeds = [f"veh{k}.v" for k in range(1, n + 1)]
    forces = train.coupling_force_names()
    # the states as rows of the trajectory (no copy); one chunked pass over the outputs the
    # summary reads (its parts share expressions: the energy's powers and the lateral
    # forces the coupler forces'), keeping the rows read at every time (the coupler forces,
    # the energy's powers) and of the lateral outputs only their maxima: memory is the
    # coupler forces and a chunk, not every name over every time
    states = state_rows(res, ["s_head"] + speeds + [f"{b.name}.p" for b in train.brakes])
    reduction = Reduction.run(res, keep=forces + energy_output_names(),
                              peaks=lateral_peaks(train))
    res.keep(forces, reduction.kept[:len(forces)])  # for the CSV and the figures
    values = {**states, **reduction.rows}
    s_head = values["s_head"]
    V, F = [values[v] for v in speeds], reduction.kept[:len(forces)]
    out = {"name": train.name, "description": train.describe(), "n_vehicles": n,
           "t_end_s": float(res.t[-1]), "dt_s": float(res.t[1] - res.t[0])}
    if train.couplings:
        out.update(force_extremes(train, res.t, F))
    warnings, overspeed = run_warnings(train, res.t, V, s_head, res, F)
    out.update({
        "initial_speed_kmh": float(V[0][0] * 3.6),
        "final_speed_kmh": float(V[0][-1] * 3.6),
        "max_speed_kmh": float(max(v.max() for v in V) * 3.6),
        "distance_m": float(s_head[-1] - s_head[0]),
        "wall_time_s": float(res.wall_time),
        "solver_steps": int(res.stats.get("nsteps", 0)),
        "energy_MJ": energy_MJ(res, values=values),
        "warnings": warnings,
        "overspeed": overspeed,
    })
    if train.brakes:
        out.update(brake_timing(train, res, values))
    lateral, lateral_warnings = lateral_summary(train, res, reduction)
    out.update(lateral)
    out["warnings"] += lateral_warnings
    return out


def lean_names(train):
    """The default CSV columns: speeds, coupler forces, brake-cylinder pressures."""
    return ([f"veh{k}.v" for k in range(1, train.n_vehicles + 1)]
            + train.coupling_force_names() + [f"{b.name}.p" for b in train.brakes])


#: the standard figures: file name -> what it shows (the name of a warning if it fails)
FIGURES = {"force_envelope.png": "force envelope along the train",
           "force_heatmap.png": "coupler-force heat map",
           "speed.png": "speeds",
           "pressures.png": "brake pipe and cylinders",
           "energy.png": "energy balance"}


#: the thread importing matplotlib during a run (preload_figures), once per process
_PRELOAD = []


def preload_figures():
    """Import matplotlib and pyplot (Agg) in a background thread: the import (~0.9 s, most
    of a small run's figures) then overlaps the integration, which runs in CasADi with the
    GIL released; :func:`plots` waits for it.  Once per process."""
    if not _PRELOAD:
        thread = threading.Thread(target=_import_pyplot, name="ltd-import-matplotlib",
                                  daemon=True)
        _PRELOAD.append(thread)
        thread.start()


def figures_ready():
    """Wait for :func:`preload_figures`'s import (before forking: a child must not inherit
    a thread holding the import lock)."""
    for thread in _PRELOAD:
        thread.join()


def _import_pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401 - imported for plots()
    except Exception:  # noqa: BLE001, S110 - plots() imports again and reports the error
        pass


def plots(train, res, summary, out, workers=None):
    """The standard figures (FIGURES, those that apply to the train), written to the folder
    ``out``; returns their paths.  A figure that fails is not drawn and does not stop the
    others: a warning naming it is appended to ``summary["warnings"]``.  The figures are
    drawn by ``workers`` processes at once (default ``default_workers()``: this one and a
    forked child while a core is idle, ltdmodel.solvers.forked), each figure whole in one
    of them."""
    figures_ready()  # matplotlib imported during the run
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures = _figures(train, res, summary)
    done = in_forks([functools.partial(_figure_file, plt, draw, out / name)
                     for name, draw in figures],
                    default_workers() if workers is None else workers)
    figs = []
    for (name, _), path in zip(figures, done):
        if isinstance(path, Exception):
            summary.setdefault("warnings", []).append(figure_warning(name, path))
        else:
            figs.append(path)
    return figs


def _figure_file(plt, draw, path):
    """Draw one figure (``draw(plt) -> Figure``) into ``path``; returns the path as text.
    Every figure the drawing opened is closed, whether it succeeds or not."""
    before = set(plt.get_fignums())
    try:
        fig = draw(plt)
        if not save_tight(fig, path):
            fig.savefig(path, dpi=FIGURE_DPI, bbox_inches="tight")
    finally:
        for num in set(plt.get_fignums()) - before:
            plt.close(num)
    return str(path)


#: dots per inch of the figures; inches of white kept around a figure's drawing
FIGURE_DPI, FIGURE_PAD = 110, 0.1


def save_tight(fig, path, margin=0.5):
    """Write ``fig`` as a PNG cropped to its drawing plus FIGURE_PAD, from one draw (Agg)
    on a canvas ``margin`` inches larger than the figure each side: ``savefig(bbox_inches=
    "tight")`` draws a figure twice, once to find its extent (both are timed in
    benchmarks/results/bench_outputs_a.txt, (e)).  The crop is the extent of the pixels unlike
    the background, so the image is within a few pixels of the tight one's size.  False
    (nothing written) when the drawing reaches the canvas's edge or the buffer is not the
    size expected: the caller saves it the usual way."""
    import io

    from matplotlib.colors import to_rgba
    from matplotlib.image import imsave
    from matplotlib.transforms import Bbox

    w, h = fig.get_size_inches()
    box = Bbox.from_extents(-margin, -margin, w + margin, h + margin)
    buf = io.BytesIO()
    fig.savefig(buf, format="raw", dpi=FIGURE_DPI, bbox_inches=box)
    raw = np.frombuffer(buf.getvalue(), np.uint8)
    width = int(round(box.width * FIGURE_DPI))
    height = raw.size // (4 * width)
    if height * width * 4 != raw.size:
        return False
    img = raw.reshape(height, width, 4)
    face = np.round(np.array(to_rgba(fig.get_facecolor())) * 255).astype(np.uint8)
    ink = img.view(np.uint32)[..., 0] != face.view(np.uint32)[0]  # a pixel as one word
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    if (rows.size == 0 or rows[0] == 0 or cols[0] == 0 or rows[-1] == height - 1
            or cols[-1] == width - 1):
        return False
    pad = int(round(FIGURE_PAD * FIGURE_DPI))
    # zlib's fastest level: level 6 took about a tenth of a figure's time; ~10 % larger files
    imsave(path, img[max(rows[0] - pad, 0):rows[-1] + pad + 1,
                     max(cols[0] - pad, 0):cols[-1] + pad + 1], dpi=FIGURE_DPI,
           pil_kwargs={"compress_level": 1})
    return True


def figure_warning(name, err):
    """The warning of a figure that failed."""
    return (f"figure: {name} ({FIGURES[name]}) was not drawn: {type(err).__name__}: "
            f"{err}")


def _figures(train, res, summary):
    """(file name, draw(plt) -> Figure) of each figure that applies to the train."""
    out = []
    if train.couplings:
        out += [("force_envelope.png", lambda plt: _envelope(plt, train, res, summary)),
                ("force_heatmap.png", lambda plt: _heatmap(plt, train, res))]
    out.append(("speed.png", lambda plt: _speeds(plt, train, res)))
    if train.brakes or getattr(train, "loco_brakes", None):
        out.append(("pressures.png", lambda plt: _pressures(plt, train, res)))
    if "energy_MJ" in summary:
        from ltdmodel.components.train.energy import energy_figure

        out.append(("energy.png", lambda plt: energy_figure(
            summary["energy_MJ"], f"{train.name}: energy over 0-{res.t[-1]:.0f} s")))
    return out


def _envelope(plt, train, res, summary):
    from matplotlib.ticker import MaxNLocator

    locos = [i + 1 for i, k in enumerate(train.kinds) if k == "locomotive"]
    k = np.arange(1, len(train.couplings) + 1)
    fig, ax = plt.subplots(figsize=(9, 3.8))
    ax.plot(k, summary["envelope_draft_kN"], "-", color="tab:red", marker=".",
            label="max draft (tension)")
    ax.plot(k, [-b for b in summary["envelope_buff_kN"]], "-", color="tab:blue",
            marker=".", label="max buff (compression), plotted negative")
    for i, v in enumerate(locos):
        ax.axvline(v, color="grey", ls=":", lw=1, label="locomotive" if i == 0 else None)
    ax.axhline(0, color="black", lw=0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("coupling k (behind vehicle k, counted from the head)")
    ax.set_ylabel("coupler force (kN)")
    ax.set_title(f"{train.name}: force envelope along the train, 0-{res.t[-1]:.0f} s")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="best", fontsize=8)
    return fig


#: the most time columns a heat map draws (a figure 9 inches wide has ~1,000 pixels)
HEATMAP_COLUMNS = 2000


def peak_bins(t, F, columns=HEATMAP_COLUMNS):
    """``(t, F)`` with the columns of ``F`` (one per time of ``t``) gathered into at most
    ``columns`` bins of equal count, each shown by its value of largest magnitude (at the
    bin's first time), so that a long run's heat map keeps every peak: pcolormesh of
    every output time of a 30-minute run (36,001) would draw millions of cells."""
    step = -(-t.size // columns)
    if step <= 1:
        return t, F
    n = -(-t.size // step) * step
    G = np.concatenate([F, np.repeat(F[:, -1:], n - t.size, axis=1)], axis=1)
    G = G.reshape(F.shape[0], -1, step)
    pick = np.abs(G).argmax(axis=2)
    return t[::step], np.take_along_axis(G, pick[..., None], axis=2)[..., 0]


def line_bins(t, y, columns=HEATMAP_COLUMNS):
    """``(t, y)`` of one line reduced to at most ``2 columns`` points, the smallest and the
    largest value of each of ``columns`` bins of equal count in their time order, and the
    last point: a line drawn through them looks as one through every output time (a bin is
    narrower than a pixel) and keeps every peak, at a fraction of Agg's work (a 30-minute
    run has 36,001 output times per line)."""
    step = -(-t.size // columns)
    if step <= 2:
        return t, y
    n = t.size // step * step
    bins = y[:n].reshape(-1, step)
    lo, hi = bins.argmin(axis=1), bins.argmax(axis=1)
    first = np.arange(0, n, step)
    picks = np.sort(np.stack([first + np.minimum(lo, hi), first + np.maximum(lo, hi)]),
                    axis=0).T.ravel()
    picks = np.unique(np.concatenate([[0], picks, np.arange(n, t.size), [t.size - 1]]))
    return t[picks], y[picks]


def _heatmap(plt, train, res):
    from matplotlib.ticker import MaxNLocator

    t, F = peak_bins(res.t, series(res, train.coupling_force_names()) / 1e3)
    k = np.arange(1, len(train.couplings) + 1)
    fig, ax = plt.subplots(figsize=(9, 4.2))
    lim = max(float(np.abs(F).max()), 1.0)
    mesh = ax.pcolormesh(t, k, F, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="nearest")
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("coupler force (kN)\ndraft (tension) > 0, buff (compression) < 0")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("coupling k (from the head)")
    ax.set_title(f"{train.name}: coupler forces over time and position")
    return fig


def _speeds(plt, train, res):
    t, n = res.t, train.n_vehicles
    picks = sorted({1, (n + 1) // 2, n})
    V = series(res, [f"veh{j}.v" for j in picks]) * 3.6
    fig, ax = plt.subplots(figsize=(9, 3.6))
    for j, v in zip(picks, V):
        ax.plot(*line_bins(t, v), label=f"vehicle {j} ({train.types[j - 1].name})")
    limits = {vt.name: vt.max_speed * 3.6 for vt in train.types if vt.max_speed}
    for tname, lim in sorted(limits.items(), key=lambda x: x[1]):
        ax.axhline(lim, ls="--", lw=1, color="grey")
        ax.annotate(f"{tname} max {lim:.0f} km/h", (t[0], lim), fontsize=7,
                    va="bottom", color="grey")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (km/h)")
    ax.set_title(f"{train.name}: speed")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=8)
    return fig


def pipe_pressure_names(train, brakes):
    """The name of each brake's local brake-pipe quantity and how to turn it into the
    pipe pressure (Pa, gauge): a control valve (brake commands) has the pressure itself
    (``brk{k}.pipe``), a single-application cylinder the reduction (``brk{k}.reduction``,
    pressure = charged pipe pressure - reduction), a pneumatic wagon brake its valve's pipe
    pressure (``brk{k}.pipe_gauge``)."""
    p0 = train.brake_data.pipe_pressure
    if getattr(train, "brake_model", "calibrated") == "pneumatic":
        return [f"{b.name}.pipe_gauge" for b in brakes], lambda y: y
    if getattr(train, "brake_commands", None):
        return [f"{b.name}.pipe" for b in brakes], lambda y: y
    return [f"{b.name}.reduction" for b in brakes], lambda y: p0 - y


def _pressures(plt, train, res):
    t = res.t
    chosen = sorted({0, len(train.brakes) // 2, len(train.brakes) - 1}) if train.brakes else []
    br = [train.brakes[i] for i in chosen]
    pipes, to_pressure = pipe_pressure_names(train, br)
    locos = list(getattr(train, "loco_brakes", []))
    Y = series(res, pipes + [f"{b.name}.p" for b in br] + [f"{b.name}.p" for b in locos])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)
    for i, b in enumerate(br):
        veh = int(b.name[3:])
        a1.plot(*line_bins(t, to_pressure(Y[i]) / 1e3), label=f"at vehicle {veh}")
        a2.plot(*line_bins(t, Y[len(br) + i] / 1e3), label=f"vehicle {veh}")
    for i, b in enumerate(locos):
        a2.plot(*line_bins(t, Y[2 * len(br) + i] / 1e3), ls="--",
                label=f"locomotive {int(b.name[4:])} (own brake)")
    a1.set_ylabel("brake-pipe pressure (kPa, gauge)")
    a2.set_ylabel("brake-cylinder pressure (kPa, gauge)")
    for a in (a1, a2):
        a.set_xlabel("time (s)")
        a.grid(True, alpha=0.4)
        if a.lines:
            a.legend(fontsize=8)
    fig.suptitle(f"{train.name}: brake pipe and cylinders")
    return fig


#: what a ConsistTarget built in this process, by target key: its train, compiled model
#: and selections (a worker builds them once for all its scenarios)
_BUILT = {}


@dataclass(frozen=True)
class ConsistTarget:
    """A consist file as ``ltd simulate`` runs it (route, catalogue, start, ``t_end`` and
    output interval ``dt`` in s); the metrics are its standard outputs (largest draft and
    buff forces with their couplings, warnings), plus ``max_coupler_force_kN``, the larger
    of the two, for the summary.  ``individual``: coupling parameters each coupling gets
    of its own (Train ``individual=``: ``("h1", "gap")``), so that a sweep can draw them
    per coupling.

    Scenario names (``groups``, ``resolve``): every model parameter and state; a vehicle
    parameter for every vehicle of a catalogue type (``C80.mass``), of a kind
    (``wagons.mass``, ``locomotives.mass``) or of a locomotive role (``master.mass``,
    ``trailing.mass``, ``remote.mass``); a wagon's payload fraction ``veh{k}.load``
    (0 tare, 1 loaded: mass = tare + load x payload, from its type's ``tare_t`` and
    ``payload_t``), also by type and kind (``C80.load``, ``wagons.load``).  From an
    equilibrium start, each scenario starts in the equilibrium of its own values."""

    path: str
    route: str | None = None
    catalogue: str | None = None
    start: str | None = None
    t_end: float = 100.0
    dt: float = 0.05
    individual: tuple = ()

    @property
    def key(self):
        return ("consist", str(Path(self.path).resolve()), self.route, self.catalogue,
                self.start, self.t_end, self.dt, tuple(self.individual))

    def _built(self):
        """{"train", "model", "groups"} of this target, built once per process."""
        if self.key not in _BUILT:
            train = consist_train(self.path, route=self.route, catalogue=self.catalogue,
                                  start=self.start, individual=tuple(self.individual))
            model = ltd.compile(train)
            _BUILT[self.key] = {"train": train, "model": model,
                                "groups": _selections(train, model)}
        return _BUILT[self.key]

    def prepare(self):
        built = self._built()
        train, model = built["train"], built["model"]
        t = np.linspace(0.0, self.t_end, int(round(self.t_end / self.dt)) + 1)

        def evaluate(params, initial):
            if train.equilibrium is not None and params:
                initial = {**train.equilibrium_start(params), **initial}
            res = ltd.simulate(model, t, params=params, initial=initial, progress=False,
                               **TOLERANCES)
            tp = _time.perf_counter()
            summary = summarise(train, res)
            summary["integration_time_s"] = res.wall_time
            summary["postprocess_time_s"] = _time.perf_counter() - tp
            out = {k: v for k, v in summary.items() if not isinstance(v, (list, dict))}
            out["warnings"] = len(summary.get("warnings", []))
            forces = [out.get("max_draft_kN"), out.get("max_buff_kN")]
            forces = [abs(f) for f in forces if isinstance(f, (int, float))]
            if forces:
                out["max_coupler_force_kN"] = max(forces)
            out["solver_steps"] = int(res.stats.get("nsteps", 0))
            return out

        return model, evaluate

    def groups(self, model=None):
        """{selection name: [model names]} (the class docstring's selections)."""
        return self._built()["groups"]

    def resolve(self, scenario):
        """The scenario in model names: each selection's value given to its members, each
        ``veh{k}.load`` turned into that wagon's mass (ModelError outside [0, 1])."""
        built = self._built()
        train, groups = built["train"], built["groups"]
        out = {}
        for name, value in scenario.items():
            for member in groups.get(name, [name]):
                out[member] = value
        for name in [n for n in out if n.startswith("veh") and n.endswith(".load")]:
            k = int(name[3:-len(".load")])
            vt, fraction = train.types[k - 1], out.pop(name)
            if vt.tare is None or vt.payload is None:
                raise ModelError(f"sweep: {name}: vehicle {k} ({vt.name}) has no tare_t and "
                                 "payload_t in its catalogue entry")
            if not 0.0 <= fraction <= 1.0:
                raise ModelError(f"sweep: {name} = {fraction:g}: a payload fraction lies in "
                                 "[0, 1] (0 tare, 1 loaded)")
            out[f"veh{k}.mass"] = vt.tare + fraction * vt.payload
        return out


def _selections(train, model):
    """{selection name: [model names]}: a vehicle parameter by catalogue type, by kind and
    by locomotive role (``C80.mass``, ``wagons.mass``, ``remote.mass``) and the wagons'
    payload fractions (``veh{k}.load``,
    ``C80.load``, ``wagons.load``); a model name is never shadowed."""
    names = set(model.parameter_names)
    roles = getattr(train, "roles", {}) or {}
    members = {}
    for k, vt in enumerate(train.types, start=1):
        keys = sorted(n.split(".", 1)[1] for n in names if n.startswith(f"veh{k}."))
        if vt.kind == "wagon" and vt.tare is not None and vt.payload is not None:
            keys.append("load")
            members[f"veh{k}.load"] = [f"veh{k}.load"]
        role = roles.get(k - 1)
        for key in keys:
            for sel in (f"{vt.name}.{key}", f"{vt.kind}s.{key}",
                        *([f"{role}.{key}"] if role else [])):
                members.setdefault(sel, []).append(f"veh{k}.{key}")
    return {sel: m for sel, m in members.items() if sel not in names}
