"""``ltd sensitivity CONSIST.toml --output NAME --params P[,P...]``: sensitivities of a
consist's outputs by name, checked by central differences of plain runs.

The outputs, the parameter names and patterns and the check are the component library's
(components/train/sensitivity.py, reached through ltdmodel/cli/registry.py); this module
reads the command line, checks its numbers before anything is built and prints the result.
"""

import json
import sys

from ltdmodel.cli import registry
from ltdmodel.cli.consist_args import add_consist_arguments
from ltdmodel.cli.study import number
from ltdmodel.errors import ModelError, SimulationError


def add_sensitivity_parser(sub):
    p = sub.add_parser(
        "sensitivity", help="sensitivities of a consist's outputs: ltd sensitivity "
        "CONSIST.toml --output max_buff --params h1,slave_lag",
        description="Derivatives of named outputs of a consist's run (max_force, max_buff, "
        "max_draft with [couplings] and @T0:T1, distance, final_speed, energy.TERM, any "
        "variable's final value) w.r.t. parameters by name or pattern (h1, cpl*.k, C80.mass, "
        "brake.commands[1].time), through IDAS, with a central-difference check of the "
        "three largest (docs/optimisation.md).")
    add_consist_arguments(p, "the true maxima are read on this grid")
    p.add_argument("--output", action="append", required=True, metavar="NAME",
                   help="an output (repeat for several)")
    p.add_argument("--params", action="append", required=True, metavar="P[,P...]",
                   help="parameters: names or patterns, comma-separated (repeatable)")
    p.add_argument("--method", choices=("auto", "forward", "adjoint"), default="auto",
                   help="forward (one sensitivity system per parameter), adjoint (one "
                   "backward run per output) or auto (forward when there are no more "
                   "parameters than outputs)")
    p.add_argument("--unnormalised", action="store_true",
                   help="dy/dp in SI units instead of d ln y / d ln p")
    p.add_argument("--smooth-max", action="store_true",
                   help="differentiate the smooth (KS) maximum of the max_* outputs instead "
                   "of their true maximum (Danskin's theorem: the maximising coupling's "
                   "force at the time of the maximum)")
    p.add_argument("--sharpness", type=number(above=0), default=None,
                   help="KS sharpness of the smooth maximum of the max_* outputs "
                   "(default 200)")
    p.add_argument("--fd-step", type=number(above=0, at_most=0.5), default=None,
                   help="first relative step of the central-difference check (default "
                   "0.01; divided by 10, down to 1e-4, while the maximiser changes or the "
                   "two sides disagree)")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    return p


def check_sensitivity_arguments(p, args):
    """The checks between options (parser ``p``): p.error."""
    from ltdmodel.cli.study import output_grid_error

    message = output_grid_error(args.t_end, args.dt)
    if message:
        p.error(message)
    args.params = [q.strip() for group in args.params for q in group.split(",")
                   if q.strip()]
    if not args.params:
        p.error("argument --params: give at least one parameter")


def run_sensitivity(args):
    lib = registry.train_sensitivity()
    options = {}
    if args.sharpness is not None:
        options["sharpness"] = args.sharpness
    if args.fd_step is not None:
        options["fd_step"] = args.fd_step
    try:
        train = registry.consist_runner().consist_train(
            args.consist, route=args.route, catalogue=args.catalogue, start=args.start,
            brake=args.brake)
        result = lib.sensitivity(train, args.output, args.params, t_end=args.t_end,
                                 dt=args.dt, method=args.method,
                                 normalised=not args.unnormalised,
                                 smooth_max=args.smooth_max, **options)
    except (ModelError, SimulationError, ValueError) as err:
        print(f"ltd sensitivity: error: {err}", file=sys.stderr)
        return 2
    result["consist"] = str(args.consist)
    result["brake_model"] = train.brake_model
    result["warnings"] = registry.consist_runner().ignored_warnings(train) + list(
        result["warnings"])
    for w in result["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps(_finite(result), indent=2, allow_nan=False))
    else:
        print(report(result))
    return 0


def _finite(value):
    import math

    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def report(r):
    kind = "d ln y / d ln p" if r["normalised"] else "dy/dp (SI)"
    params = list(r["parameters"])
    width = max([len(p) for p in params] + [10]) + 2
    lines = [f"{r['consist']}: {kind}, {r['method']} sensitivities over {r['t_end_s']:g} s"]
    for name, value in r["outputs"].items():
        ks = r["smooth_maximum"].get(name)
        extra = f" (smooth maximum {ks:.6g})" if ks is not None else ""
        where = r["peaks"].get(name)
        if where is not None:
            extra += f" at {where['time_s']:.3f} s on cpl{where['coupling']}"
            if where["one_sided"] and not r["smooth_max"]:
                extra += ", one-sided (a second peak within the tie tolerance)"
        lines.append(f"  {name} = {value:.6g}{extra}")
    if r["peaks"]:
        lines.append("  max_* differentiated: " + (
            "smooth maximum (KS)" if r["smooth_max"] else "true maximum (Danskin)"))
    lines.append("  " + " " * 24 + "".join(f"{p:>{width}s}" for p in params))
    for name, row in r["sensitivities"].items():
        lines.append(f"  {name:24s}" + "".join(f"{row[p]:>{width}.4g}" for p in params))
    for name, row in r["finite_difference_check"].items():
        for p, c in row.items():
            lines.append(f"  check d {name} / d {p}: {c['sensitivity']:.4g}, central "
                         f"differences {c['central_difference']:.4g} at +-"
                         f"{100 * c['step']:g} % ({100 * c['relative_difference']:.1f} % "
                         "apart)")
    return "\n".join(lines)
