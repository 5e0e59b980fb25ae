"""The options that ``ltd sensitivity`` and ``ltd optimise`` share: the consist file, the
run's end time and output grid, and what overrides the consist (route, catalogue, start)."""

from ltdmodel.cli.study import number


def add_consist_arguments(p, dt_help):
    """Add CONSIST, --t-end, --dt (``dt_help``: what the grid is for), --route,
    --catalogue, --start and --brake to the parser ``p``."""
    p.add_argument("consist", help="consist TOML file (components/data/consist.py)")
    p.add_argument("--t-end", type=number(above=0), default=30.0,
                   help="end time (s, default 30)")
    p.add_argument("--dt", type=number(above=0), default=0.01,
                   help=f"output interval of the plain runs (s, default 0.01): {dt_help}")
    p.add_argument("--route", help="route TOML file; overrides the consist's route")
    p.add_argument("--catalogue", help="catalogue folder overlaid on the built-in one")
    p.add_argument("--start", choices=("equilibrium", "slack"), default=None,
                   help="initial couplers: static equilibrium (default) or mid-slack")
    p.add_argument("--brake", choices=("calibrated", "pneumatic"), default=None,
                   help="brake model over the consist's (default: the consist's [brake] "
                        "model, else pneumatic unless the consist gives keys of the "
                        "calibrated law: docs/user-guide.md, 'Which brake a consist file "
                        "gets')")
