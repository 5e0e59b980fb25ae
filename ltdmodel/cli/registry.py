"""The registry: the one place where the ``ltd`` command reaches the studies and the
component library (tests/test_layering.py holds every other framework module to that).

Studies are found through the entry-point group ``ltdmodel.studies``, so a third-party
package can add its own; the component library's runners (``ltd simulate``, a consist
as a sweep target) are imported here by name, when a command needs them.
"""

import argparse
from dataclasses import dataclass
from importlib.metadata import entry_points

from ltdmodel.errors import ModelError


def studies():
    """{name: entry point} of every registered study."""
    return {ep.name: ep for ep in entry_points(group="ltdmodel.studies")}


def study_arguments(name, argv=()):
    """(study, parsed options) of a registered study, as ``ltd run NAME ARGV`` parses them
    (with ``no_plots`` set): used by sweeps to rebuild a study's model on a worker."""
    eps = studies()
    if name not in eps:
        raise ModelError(f"unknown study {name!r}; known: {', '.join(sorted(eps))}")
    study = eps[name].load()
    p = argparse.ArgumentParser(prog=f"ltd run {name}")
    study.add_arguments(p)
    args = p.parse_args(list(argv))
    message = study.check(args) if study.check is not None else None
    if message:
        p.error(message)
    args.no_plots, args.json, args.out = True, True, None
    return study, args


def consist_runner():
    """The component library's consist runner (components/train/run.py): ``run_consist``,
    ``plots``, ``figures_ready``, ``lean_names``, ``ConsistTarget``."""
    from ltdmodel.components.train import run

    return run


def train_sensitivity():
    """The component library's sensitivities of a train's outputs by name
    (components/train/sensitivity.py): ``sensitivity``, ``output_specs``,
    ``select_parameters``."""
    from ltdmodel.components.train import sensitivity

    return sensitivity


def train_optimise():
    """The component library's optimisation of a train's outputs
    (components/train/optimise.py): ``optimise``, ``Constraint``."""
    from ltdmodel.components.train import optimise

    return optimise


@dataclass(frozen=True)
class StudyTarget:
    """A registered study (``ltd list``) run through its ``prepare(args)`` hook, which
    returns ``(model, evaluate)`` with ``evaluate(params, initial) -> dict of metrics``.
    ``argv``: the study's own options (``("--gear", "lookup")``)."""

    study: str
    argv: tuple = ()

    @property
    def key(self):
        return ("study", self.study, tuple(self.argv))

    def prepare(self):
        study, args = study_arguments(self.study, list(self.argv))
        if getattr(study, "prepare", None) is None:
            raise ModelError(f"study '{self.study}' cannot be swept: it has no prepare() "
                             "hook (sweepable: ltd sweep --help)")
        return study.prepare(args)
