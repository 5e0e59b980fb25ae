"""compile(): a component tree as one semi-explicit, index-1 DAE, in named passes.

1. :mod:`~ltdmodel.compiler.flatten`: parameters, variables, equations and outputs with full
   names, in depth-first order (banded Jacobian along a train), each equation with its
   owner component;
2. :mod:`~ltdmodel.compiler.connect`: each set of connected flanges gives equal velocities and a
   zero force sum; an unconnected flange gets f = 0;
3. :mod:`~ltdmodel.compiler.aliases`: ``a = +-b`` merged with a signed union-find; two states in
   one class are two inertias connected rigidly (index 2) and are reported;
4. :mod:`~ltdmodel.compiler.definitions`: ``z = expr`` (including ``der(x) = expr``) substituted
   away, so connection equalities never reach IDAS;
5. :mod:`~ltdmodel.compiler.structure`: what remains must be square and structurally regular
   (maximum bipartite matching), otherwise the unmatched equations or unknowns are named;
6. :mod:`~ltdmodel.compiler.grouping` (run by the Model on first use): one template per component
   structure, mapped over its instances, for the compiled kernels;
7. :mod:`~ltdmodel.compiler.assemble`: the flat DAE, the observables, the symbol check, the
   states in the order of the Newton matrix's sparse LU (:mod:`~ltdmodel.compiler.ordering`),
   the Model.

Parameters stay symbolic: changing one never recompiles.  docs/architecture.md has the
picture.
"""

from dataclasses import dataclass

from ltdmodel.compiler.aliases import eliminate_aliases, variables
from ltdmodel.compiler.assemble import VarInfo, assemble
from ltdmodel.compiler.connect import connect_flanges
from ltdmodel.compiler.definitions import find_definitions
from ltdmodel.compiler.flatten import check_names, flatten
from ltdmodel.compiler.structure import check_structure
from ltdmodel.errors import ModelError
from ltdmodel.modelling.collection import built_without_collection
from ltdmodel.modelling.component import Component

__all__ = ["compile", "PASSES", "VarInfo"]


@dataclass
class Compilation:
    """What the passes have found so far (each pass reads the fields before its own)."""

    system: Component
    flat: object = None  # flatten
    var: object = None  # aliases: the variables
    al: object = None  # aliases: the classes
    dfn: object = None  # definitions
    st: object = None  # structure
    model: object = None  # assemble


def _flatten(c):
    c.flat = flatten(c.system)


def _connect(c):
    connect_flanges(c.flat)
    check_names(c.flat)


def _aliases(c):
    c.var = variables(c.flat)
    c.al = eliminate_aliases(c.flat, c.var)


def _definitions(c):
    c.dfn = find_definitions(c.var, c.al)


def _structure(c):
    c.st = check_structure(c.var, c.al, c.dfn)


def _assemble(c):  # the Model runs the grouping pass (6) itself, on first use
    c.model = assemble(c.flat, c.var, c.al, c.dfn, c.st)


#: the passes of compile(), in order (the module docstring says what each does)
PASSES = (("flatten", _flatten), ("connect", _connect), ("aliases", _aliases),
          ("definitions", _definitions), ("structure", _structure), ("assemble", _assemble))


@built_without_collection  # the passes free almost nothing (ltdmodel.modelling.collection)
def compile(system):  # noqa: A001 - the natural name; ltdmodel.compiler is the API
    """Run the :data:`PASSES` on ``system`` and return its
    :class:`~ltdmodel.compiler.model.Model`."""
    if not isinstance(system, Component):
        raise ModelError(f"compile() takes a Component, got {system!r}")
    c = Compilation(system)
    for _, run in PASSES:
        run(c)
    c.model.solver_defaults = dict(system.solver_defaults)
    return c.model
