"""``ltd optimise CONSIST.toml --vary P=LOW:HIGH --minimise OUTPUT [--subject-to C]``: the
optimum of a consist's output over its parameters, verified by a plain re-simulation.

The outputs, the parameter names and patterns and the optimisation are the component
library's (components/train/optimise.py, reached through ltdmodel/cli/registry.py); this
module reads the command line, checks the syntax of ``--vary`` and ``--subject-to`` before
anything is built and prints the result.
"""

import json
import sys

from ltdmodel.cli import registry
from ltdmodel.cli.consist_args import add_consist_arguments
from ltdmodel.cli.study import integer, number
from ltdmodel.errors import ModelError, SimulationError


def add_optimise_parser(sub):
    p = sub.add_parser(
        "optimise", help="optimise a consist's output over its parameters: ltd optimise "
        "CONSIST.toml --vary slave_lag=0:10 --minimise max_buff",
        description="Minimise an output of a consist's run (the outputs of ltd sensitivity: "
        "max_force, max_buff, max_draft, distance, final_speed, energy.TERM, a variable's "
        "final value) over parameters with bounds (--vary P=LOW:HIGH, names and patterns "
        "as ltd sensitivity reads them), subject to constraints on outputs "
        "(distance<=1.05x: relative to the starting point; final_speed<=0.1: SI), by "
        "IPOPT with exact gradients from a coarse grid's best point, verified by a plain "
        "re-simulation (docs/optimisation.md).")
    add_consist_arguments(p, "true maxima are read on this grid")
    p.add_argument("--vary", action="append", required=True, metavar="P=LOW:HIGH",
                   help="a decision variable and its bounds in SI (repeat for several)")
    p.add_argument("--minimise", required=True, metavar="OUTPUT", help="the objective")
    p.add_argument("--subject-to", action="append", default=[], metavar="CONSTRAINT",
                   help="OUTPUT<=VALUE, OUTPUT>=VALUE, or OUTPUT<=FACTORx relative to the "
                   "starting point (repeatable)")
    p.add_argument("--grid", type=integer(2), default=None,
                   help="points per variable of the globalising grid (default 3)")
    p.add_argument("--design", choices=("full", "half"), default=None,
                   help="the grid in full (default) or, with --grid 2 and three or more "
                   "variables, its half fraction: 2^(k-1) corners holding every pair of "
                   "bounds")
    p.add_argument("--min-improvement", type=number(above=0, at_most=1), default=None,
                   metavar="FRACTION",
                   help="stop IPOPT after an iteration that lowers the objective by less "
                   "than this fraction of it (e.g. 0.01, the verification's; default: "
                   "IPOPT's own criteria)")
    p.add_argument("--cheap-trials", action="store_true",
                   help="evaluate IPOPT's trial points by runs without sensitivities, a run "
                   "with gradients only where IPOPT asks for a gradient")
    p.add_argument("--no-ipopt-scaling", action="store_true",
                   help="no gradient-based scaling by IPOPT (it costs a run with gradients "
                   "at the start; the objective is already divided by its start's value)")
    p.add_argument("--max-iter", type=integer(1), default=None,
                   help="IPOPT iteration limit (default 12)")
    p.add_argument("--sharpness", type=number(above=0), default=None,
                   help="KS sharpness of the max_* outputs (default 200)")
    p.add_argument("--gradient-reltol", type=number(above=0, at_most=0.01), default=None,
                   help="IDAS reltol of the runs with gradients (abstol 1/100 of it; "
                   "default: the plain runs' 1e-6 / 1e-8)")
    p.add_argument("--sensitivity-abstol", type=number(above=0, at_most=1), default=None,
                   help="IDAS abstol of the forward directions (d state / d ln p, scaled "
                   "states) in the runs with gradients (default: the states' abstol); "
                   "looser takes fewer steps (docs/optimisation.md)")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    return p


def parse_vary(text):
    """``P=LOW:HIGH`` -> (P, (LOW, HIGH)), or the message of a usage error."""
    name, eq, bounds = text.partition("=")
    lo, colon, hi = bounds.partition(":")
    if not (eq and colon and name.strip()):
        return f"argument --vary: write P=LOW:HIGH, got {text!r}"
    try:
        a, b = float(lo), float(hi)
    except ValueError:
        return f"argument --vary: bounds of {name.strip()!r} must be numbers, got {bounds!r}"
    if not a < b:
        return f"argument --vary: {name.strip()}: LOW must be below HIGH, got {bounds}"
    return name.strip(), (a, b)


def check_optimise_arguments(p, args):
    """The checks of --dt, --vary and --subject-to (parser ``p``): p.error."""
    from ltdmodel.cli.study import output_grid_error

    message = output_grid_error(args.t_end, args.dt)
    if message:
        p.error(message)
    if args.design == "half" and args.grid != 2:
        p.error("argument --design: half is a two-level design: give --grid 2")
    vary = {}
    for text in args.vary:
        parsed = parse_vary(text)
        if isinstance(parsed, str):
            p.error(parsed)
        if parsed[0] in vary:
            p.error(f"argument --vary: {parsed[0]} is given twice")
        vary[parsed[0]] = parsed[1]
    args.vary = vary
    lib = registry.train_optimise()
    for text in args.subject_to:
        try:
            lib.Constraint(text)
        except ModelError as err:
            p.error(f"argument --subject-to: {err}")


def run_optimise(args):
    lib = registry.train_optimise()
    options = {k: getattr(args, k) for k in ("grid", "max_iter", "sharpness", "design",
                                             "min_improvement")
               if getattr(args, k) is not None}
    if args.cheap_trials:
        options["cheap_trials"] = True
    if args.no_ipopt_scaling:
        options["ipopt_options"] = {"ipopt.nlp_scaling_method": "none"}
    grad = {}
    if args.gradient_reltol is not None:
        grad = {"reltol": args.gradient_reltol, "abstol": args.gradient_reltol / 100}
    if args.sensitivity_abstol is not None:
        grad["fsens_abstol"] = args.sensitivity_abstol
    if grad:
        options["gradient_tolerances"] = grad
    try:
        train = registry.consist_runner().consist_train(
            args.consist, route=args.route, catalogue=args.catalogue, start=args.start,
            brake=args.brake)
        result = lib.optimise(train, args.vary, args.minimise, args.subject_to,
                              t_end=args.t_end, dt=args.dt, **options)
    except (ModelError, SimulationError, ValueError) as err:
        print(f"ltd optimise: error: {err}", file=sys.stderr)
        return 2
    result["consist"] = str(args.consist)
    result["brake_model"] = train.brake_model
    result["warnings"] = registry.consist_runner().ignored_warnings(train) + list(
        result["warnings"])
    for w in result["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps(result, indent=2, allow_nan=False))
    else:
        print(report(result))
    return 0 if result["verified"] else 1


def report(r):
    lines = [f"{r['consist']}: minimise {r['minimise']} over {r['t_end_s']:g} s"]
    for name, value in r["optimum"].items():
        lo, hi = r["bounds"][name]
        lines.append(f"  {name} = {value:.6g} (bounds {lo:g}:{hi:g}, starting point "
                     f"{r['baseline'][name]:.6g}, IPOPT from {r['start'][name]:.6g})")
    lines.append(f"  {r['minimise']}: {r['objective']:.6g} (starting point "
                 f"{r['objective_start']:.6g})")
    for text, value in r["constraints"].items():
        lines.append(f"  {text}: {value:.6g} (limit {r['limits'][text]:.6g})")
    v = r["verification"]
    lines.append(f"  verified by a plain re-simulation: {'yes' if r['verified'] else 'NO'} "
                 f"(constraints met: {'yes' if v['constraints_met'] else 'no'}; best "
                 f"feasible grid point {v['best_feasible_grid']:.6g}: "
                 f"{'not better' if v['not_worse_than_grid'] else 'BETTER'})")
    c = r["evaluation_counts"]
    lines.append(f"  {r['evaluations']:.1f} plain-run equivalents: {c['plain_runs']} plain "
                 f"runs, {c['gradient_runs']} runs with gradients at "
                 f"{c['gradient_run_cost']:.2f} each; IPOPT {r['ipopt']['iterations']} "
                 f"iterations ({r['ipopt']['status']})")
    return "\n".join(lines)
