"""Pass 2, connect: each set of connected connectors gives equal across variables and a
zero sum of through variables (flanges: velocities equal, forces summing to zero; pneumatic
ports: pressures equal, mass flows summing to zero); an unconnected connector carries no
flow (a flange no force, a port no mass flow).  Each set is first shown to its connector
class's ``check_set`` (a domain may refuse a set it cannot integrate).

Connections made in different components that share a flange are merged into one set.
The equations are owned by the component whose connect() made the set (an unconnected
flange's by the flange's component).
"""

import casadi as ca

from ltdmodel.errors import ModelError
from ltdmodel.modelling.component import LazyText


def connect_flanges(flat):
    """Append the connection equations to ``flat.eqs``."""
    root = flat.root
    flange_sets = {}  # id(flange) -> set id
    sets = []
    set_owner = {}  # set id -> the component whose connect() made it
    for comp in root.walk():
        for group in comp.declared_connections():
            ids = {flange_sets[id(f)] for f in group if id(f) in flange_sets}
            merged = [f for k in ids for f in sets[k]]
            for f in group:
                if id(f) not in flange_sets:
                    merged.append(f)
            new = len(sets)
            sets.append(merged)
            set_owner[new] = flat.owner(comp)
            for k in ids:
                sets[k] = []
            for f in merged:
                flange_sets[id(f)] = new
    for comp in root.walk():
        for fl in comp.declared_flanges().values():
            if id(fl) not in flange_sets:
                flange_sets[id(fl)] = len(sets)
                sets.append([fl])
    # the residuals first, each operation done once over all the sets (a column minus a
    # column is the same scalar nodes as the scalars' minus, which costs ~25 us from
    # Python), then appended in the sets' order; labels are written when first shown
    sets = [(k, group) for k, group in enumerate(sets) if group]
    for _, group in sets:
        type(group[0]).check_set(group)
        first = group[0]
        if len(group) == 1 and getattr(first, "required", False):  # an end left free
            raise ModelError(f"{first.kind} '{first.path}' is not connected: "
                             f"{first.owner._where()} needs both ends connected")
    pairs = [(a, b) for _, group in sets for a, b in zip(group[:-1], group[1:])]
    diffs = iter(_columns([a.across_variable() for a, _ in pairs],
                          [b.across_variable() for _, b in pairs], ca.minus))
    sums = iter(_sums([[f.through_variable() for f in group] for _, group in sets
                       if len(group) > 1]))
    for k, group in sets:
        first = group[0]
        if len(group) == 1:
            own = flat.owner(first.owner)
            flat.eqs.append((first.through_variable(),
                             LazyText(_unconnected, exprs=(first,)), own))
            continue
        own = set_owner[k]
        for a, b in zip(group[:-1], group[1:]):
            flat.eqs.append((next(diffs), LazyText(_equal, exprs=(group, a, b)), own))
        flat.eqs.append((next(sums), LazyText(_summed, exprs=(group,)), own))


# the labels (module functions: a label is then a LazyText and a tuple, no closure)
def _names(group):
    return ", ".join(f.path for f in group)


def _unconnected(f):
    return f"unconnected {f.kind} {f.path}: {f.through} == 0"


def _equal(group, a, b):
    return f"connect({_names(group)}): {a.path}.{a.across} == {b.path}.{b.across}"


def _summed(group):
    return f"connect({_names(group)}): sum of {group[0].flows} == 0"


def _columns(xs, ys, op):
    """``[op(x, y) for x, y in zip(xs, ys)]`` (SX scalars) as one operation on two columns,
    elementwise the same nodes."""
    if not xs:
        return []
    return ca.vertsplit(op(ca.vertcat(*xs), ca.vertcat(*ys)))


def _sums(terms):
    """Each list of ``terms`` summed left to right (``((t0 + t1) + t2) + ...``, the same
    nodes as Python's sum from the first), one column addition per position."""
    totals = [t[0] for t in terms]
    for n in range(1, max(map(len, terms), default=1)):
        at = [k for k, t in enumerate(terms) if len(t) > n]
        for k, v in zip(at, _columns([totals[k] for k in at], [terms[k][n] for k in at],
                                     ca.plus)):
            totals[k] = v
    return totals
