"""``ltd``: run the studies.  ``ltd list``; ``ltd run NAME [options]``; ``ltd simulate
CONSIST.toml [options]`` runs any consist file (components.train.run); ``ltd sensitivity
CONSIST.toml --output NAME --params P`` differentiates its outputs (ltdmodel.cli.sensitivity);
``ltd optimise CONSIST.toml --vary P=LOW:HIGH --minimise OUTPUT`` optimises them
(ltdmodel.cli.optimise).

Studies and the component library's runners come from the registry
(ltdmodel/cli/registry.py), so the rest of the framework never imports them.
"""

import argparse
import json
import math
import sys
import time

from ltdmodel.cli import registry
from ltdmodel.cli.optimise import add_optimise_parser, check_optimise_arguments, run_optimise
from ltdmodel.cli.sensitivity import (
    add_sensitivity_parser,
    check_sensitivity_arguments,
    run_sensitivity,
)
from ltdmodel.cli.study import compare, number, output_grid_error
from ltdmodel.cli.sweep import add_sweep_parser, check_sweep_arguments, run_sweep, split_argv
from ltdmodel.config import OUTPUT_WORKERS
from ltdmodel.errors import ModelError, SimulationError
from ltdmodel.files import read_text
from ltdmodel.solvers.forked import default_workers, in_forks
from ltdmodel.solvers.result import check_csv_writer
from ltdmodel.solvers.timing import run_times


def main(argv=None):
    eps = registry.studies()
    parser = argparse.ArgumentParser(prog="ltd", description="ltdmodel: longitudinal "
                                     "train dynamics studies")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the studies")
    sim = sub.add_parser("simulate", help="run any consist file: ltd simulate CONSIST.toml",
                         description="Simulate a consist file (its route and driving "
                         "schedule) and report the largest draft and buff forces, warnings "
                         "and figures.")
    _simulate_arguments(sim)
    sweep = add_sweep_parser(sub)
    sens = add_sensitivity_parser(sub)
    opt = add_optimise_parser(sub)
    argv = sys.argv[1:] if argv is None else list(argv)
    loaded, parsers = _add_study_parsers(sub, eps, argv)
    argv, study_args = split_argv(argv)
    try:  # bad arguments: a usage message naming the option, exit status 2, nothing built
        args = parser.parse_args(argv)
        if args.command == "simulate":
            _check_simulate_arguments(sim, args)
        elif args.command == "sweep":
            check_sweep_arguments(sweep, args, study_args)
        elif args.command == "sensitivity":
            check_sensitivity_arguments(sens, args)
        elif args.command == "optimise":
            check_optimise_arguments(opt, args)
        elif args.command == "run" and loaded[args.study].check is not None:
            message = loaded[args.study].check(args)
            if message:
                parsers[args.study].error(message)
    except SystemExit as exit_:
        return exit_.code
    if args.command == "simulate":
        return _simulate(args)
    if args.command == "sweep":
        args.study_args = study_args
        return run_sweep(args)
    if args.command == "sensitivity":
        return run_sensitivity(args)
    if args.command == "optimise":
        return run_optimise(args)
    if args.command == "list":
        for name, ep in sorted(eps.items()):
            print(f"{name:20s} {ep.load().help}")
        return 0
    return _run_study(args, loaded[args.study])


def _add_study_parsers(sub, eps, argv):
    """``ltd run NAME``'s parsers: (the loaded study modules, their parsers) by name.  A
    study's module is imported only when it is run (or `ltd run` lists them all):
    importing every study costs ~0.4 s (identify-gear imports scipy.optimize)."""
    run = sub.add_parser("run", help="run a study: ltd run NAME --help")
    studies = run.add_subparsers(dest="study", required=True, metavar="NAME")
    loaded, parsers = {}, {}
    wanted = argv[1] if len(argv) >= 2 and argv[0] == "run" else None
    load_all = bool(argv) and argv[0] == "run" and wanted is None
    for name, ep in sorted(eps.items()):
        if name != wanted and not load_all:
            studies.add_parser(name)
            continue
        study = ep.load()
        loaded[name] = study
        p = parsers[name] = studies.add_parser(name, help=study.help, description=study.help)
        study.add_arguments(p)
        p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
        p.add_argument("--out", default=f"ltd-output/{name}", help="folder for figures "
                       f"(default ltd-output/{name}/)")
        p.add_argument("--no-plots", action="store_true", help="skip the figures")
        p.add_argument("--compare", metavar="FILE", help="compare the result with a JSON "
                       "file (docs/results/) within the study's tolerances; exit status 1 "
                       "outside them")
    return loaded, parsers


def _run_study(args, study):
    """``ltd run NAME``: the study's run, its report or JSON, and --compare; the exit
    status."""
    reference = None
    if args.compare:
        reference = _reference(args.study, study, args.compare)
        if isinstance(reference, int):
            return reference
    t0 = time.perf_counter()
    try:
        result = study.run(args)
    except (ModelError, SimulationError, ValueError) as err:
        print(f"ltd run {args.study}: error: {err}", file=sys.stderr)
        return 2
    figures = result.pop("figures", [])
    failure = result.get("failure")
    # several cases of one study (e.g. Table 1's bench tests) print as a JSON list
    cases = "cases" in result and set(result) <= {"gear", "cases"}
    data = _finite(result["cases"] if cases else result)
    if not cases and isinstance(data, dict):
        data.update(_study_times(data, time.perf_counter() - t0))
    if args.json:
        print(json.dumps(data, indent=2, allow_nan=False))
        for f in figures:
            print(f"figure: {f}", file=sys.stderr)
    else:
        print(study.report(result) if study.report else json.dumps(data, indent=2,
                                                                   allow_nan=False))
        for f in figures:
            print(f"figure: {f}")
    status = 0
    if failure:
        print(f"ltd run {args.study}: failed: {failure}", file=sys.stderr)
        status = 1
    if reference is not None:
        lines, ok = compare(data, reference, study.tolerances)
        for line in lines:
            print(f"compare {args.compare}: {line}", file=sys.stderr)
        if not ok:
            print(f"ltd run {args.study}: the result differs from {args.compare} beyond the "
                  "tolerances", file=sys.stderr)
            status = 1
    return status

def _study_times(data, total):
    """The run times of a study's JSON (ltdmodel.solvers.timing): build and integration are
    the study's own ``compile_time_s`` and ``wall_time_s`` where it reports both (a study
    that reports no build time has no integration time of its own to give: its
    ``wall_time_s`` may be an optimisation or several runs), post-processing the rest of
    the total (outputs, summary, figures); otherwise only the total and the memory."""
    build, integration = data.get("compile_time_s"), data.get("wall_time_s")
    if not (isinstance(build, float) and isinstance(integration, float)):
        return run_times(None, None, None, total)
    return run_times(build, integration, max(total - build - integration, 0.0), total)


def _finite(value):
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _reference(name, study, path):
    """The parsed JSON of ``--compare FILE``, or an exit status after an error message."""
    if not study.tolerances:
        print(f"ltd run {name}: error: --compare: this study declares no tolerances",
              file=sys.stderr)
        return 2
    try:
        return json.loads(read_text(path, "JSON result file"))
    except ModelError as err:
        print(f"ltd run {name}: error: --compare: {err}", file=sys.stderr)
    except json.JSONDecodeError as err:
        print(f"ltd run {name}: error: --compare: {path}: not valid JSON: {err}",
              file=sys.stderr)
    return 2


def _simulate_arguments(p):
    p.add_argument("consist", help="consist TOML file (components/data/consist.py)")
    p.add_argument("--route", help="route TOML file ([gradient], [curves]); overrides the "
                   "consist's route")
    p.add_argument("--t-end", type=number(above=0), default=None,
                   help="end time (s, default 100; with --replay the record's end)")
    p.add_argument("--dt", type=number(above=0), default=0.05, help="output interval (s, "
                   "default 0.05, at most --t-end; the extremes are read on this grid)")
    p.add_argument("--start", choices=("equilibrium", "slack"), default=None,
                   help="initial couplers: static equilibrium (default) or mid-slack")
    p.add_argument("--catalogue", help="catalogue folder overlaid on the built-in one")
    p.add_argument("--replay", metavar="CSV", help="a measured run: the head follows the "
                   "speed (speed_kmh) or position (position_m) history of this CSV file "
                   "(column time_s); docs/user-guide.md, 'Replaying a measured run'")
    p.add_argument("--brake", choices=("calibrated", "pneumatic"), default=None,
                   help="brake model over the consist's [brake] model (default: the "
                        "consist's, else pneumatic, unless the consist gives keys of the "
                        "calibrated law or has no locomotive or [pneumatic] data); "
                        "pneumatic leaves out the consist's calibrated-brake keys, with a "
                        "warning")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    p.add_argument("--out", default=None, help="folder for figures (default "
                   "ltd-output/NAME/)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--csv", help="write the time series to this CSV file (speeds, coupler "
                   "forces, brake-cylinder pressures; --all for every variable)")
    p.add_argument("--all", action="store_true", help="with --csv: every variable")


def _check_simulate_arguments(p, args):
    """The checks between the options of ``ltd simulate`` (parser ``p``): p.error."""
    message = output_grid_error(100.0 if args.t_end is None else args.t_end, args.dt)
    if message:
        p.error(message)


def _simulate(args):
    """Run the consist, then keep what was computed whatever a figure does: the CSV,
    OUT/summary.json beside the figures and (without --json) the text report are written
    by this process, before the figures or, with a core idle, while a forked child draws
    them; a figure that fails is a warning (on stderr and in the summary), never the end
    of the run."""
    from pathlib import Path

    t0 = time.perf_counter()
    lean_names, plots, run_consist, figures_ready = (
        getattr(registry.consist_runner(), n)
        for n in ("lean_names", "plots", "run_consist", "figures_ready"))

    try:
        if args.csv:
            check_csv_writer()  # before the run: LTDMODEL_CSV_WRITER is read at the CSV
        train, res, summary = run_consist(args.consist, t_end=args.t_end, dt=args.dt,
                                          route=args.route, catalogue=args.catalogue,
                                          start=args.start, brake=args.brake,
                                          replay=args.replay, figures=not args.no_plots)
    except (ModelError, SimulationError, ValueError) as err:
        print(f"ltd simulate: error: {err}", file=sys.stderr)
        return 2
    tp, post = time.perf_counter(), summary["postprocess_time_s"]
    summary["figures"] = []
    folder = None if args.no_plots else Path(args.out or f"ltd-output/{train.name}")

    def files():
        """The CSV, OUT/summary.json and the report: this process's work."""
        if args.csv:
            try:
                res.to_csv(args.csv, None if args.all else lean_names(train),
                           workers=1 if overlap else None)
                summary["csv"] = args.csv
            except OSError as err:
                summary["warnings"].append(f"csv: {args.csv} was not written: {err}")
        if folder is not None:
            _write_summary(folder, _timed(summary, post, tp, t0))
        if not args.json:
            print(_report(_timed(summary, post, tp, t0)), flush=True)

    def figures():
        """The figures and their warnings (drawn on a copy of the summary)."""
        drawn = dict(summary, warnings=[])
        paths = plots(train, res, drawn, folder,
                      workers=OUTPUT_WORKERS if overlap else None)
        return paths, drawn["warnings"]

    # with a core idle, a forked child draws the figures (sharing them with a child of its
    # own: the files take this process a fraction of the figures' time) while this process
    # writes the files: a figure that fails, even by killing its process, cannot lose them
    # (without a fork, in_forks runs the two here, the files first)
    overlap = bool(args.csv) and folder is not None and default_workers() > 1
    if overlap:
        figures_ready()  # the matplotlib import's thread ends before the fork
    tasks = [files] + ([figures] if folder is not None else [])
    done = in_forks(tasks, 2 if overlap else 1)
    if isinstance(done[0], Exception):
        raise done[0]
    if folder is not None:
        drawn = done[1]
        if isinstance(drawn, Exception):
            drawn = ([], [f"figures: none was drawn: {type(drawn).__name__}: {drawn}"])
        summary["figures"], warned = drawn
        summary["warnings"].extend(warned)
        if not args.json:
            for w in warned:
                print(f"warning: {w}", file=sys.stderr)
            for f in summary["figures"]:
                print(f"figure: {f}")
    _timed(summary, post, tp, t0)  # the final times, the same in the file and on stdout
    if folder is not None:
        _write_summary(folder, summary)
    if args.json:
        for w in summary["warnings"]:
            print(f"warning: {w}", file=sys.stderr)
        print(json.dumps(_finite(summary), indent=2, allow_nan=False))
    return 0


def _timed(summary, post, tp, t0):
    """``summary`` with its run times brought up to now (ltdmodel.solvers.timing):
    post-processing is ``post`` (the summary's own) plus everything since ``tp`` (CSV,
    JSON, figures), the total everything since ``t0``; returns ``summary``."""
    now = time.perf_counter()
    summary.update(run_times(summary["build_time_s"], summary["integration_time_s"],
                             post + now - tp, now - t0))
    return summary


def _write_summary(folder, summary):
    """FOLDER/summary.json: the run's summary, kept beside the figures."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(_finite(summary), indent=2,
                                                    allow_nan=False) + "\n")


def _report(r):
    lines = [f"{r['name']}: {r['description']}, {r['t_end_s']:g} s from "
             f"{r['initial_speed_kmh']:.1f} km/h ({r['start']} start)"]
    if "max_draft_kN" in r:
        for kind, sense in (("draft", "tension"), ("buff", "compression")):
            if r[f"max_{kind}_kN"] is None:
                lines.append(f"max {kind:5s}     none: no coupling was in {kind} ({sense}) "
                             "during the run")
                continue
            lines.append(f"max {kind:5s} {r[f'max_{kind}_kN']:8.1f} kN at coupling "
                         f"{r[f'max_{kind}_coupling']} ({r[f'max_{kind}_position_m']:.0f} m "
                         f"from the head), t = {r[f'max_{kind}_time_s']:.2f} s")
    if r.get("max_LV") is not None:
        lines.append(f"max wheel L/V {r['max_LV']:.2f} at vehicle {r['max_LV_vehicle']} "
                     f"({r['max_LV_position_m']:.0f} m on the route), t = "
                     f"{r['max_LV_time_s']:.2f} s; max lateral coupler force "
                     f"{r['max_lateral_coupler_kN']:.1f} kN")
    lines.append(f"speed {r['final_speed_kmh']:.1f} km/h at the end (max "
                 f"{r['max_speed_kmh']:.1f}), {r['distance_m']:.0f} m travelled")
    lines.append(f"build {r['build_time_s']:.2f} s, integrate {r['integration_time_s']:.2f} s "
                 f"({r['solver_steps']} IDAS steps), outputs {r['postprocess_time_s']:.2f} s, "
                 f"total {r['total_time_s']:.2f} s, peak memory {r['peak_memory_MB']:.0f} MB")
    lines += [f"warning: {w}" for w in r["warnings"]]
    lines += [f"figure: {f}" for f in r.get("figures", [])]
    return "\n".join(lines)
