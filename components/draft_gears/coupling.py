"""Coupling: the connection between two vehicles as one unit, as in the paper.

Each gear model of the registry (components.draft_gears.registry) builds its own unit
from the two gears' catalogue data (its ``couple``); what follows is how the friction
models do it (the elastic model: components.draft_gears.elastic_gear).

Coupler slack, then the two vehicles' draft gears in series (equal force, strokes
adding), then the solid stop.  Two gears in series whose forces were both states,
tied by an equal-force equation, would make an index-2 system; instead the unit's
characteristic is built here from the two gears' curves, at equal force
(``series_curve``), and the unit is one FrictionGear with one force state.

For the wedge-spring model the main springs are combined at equal spring force; this
is exact when both gears share the wedge angle and the friction law (eq 8).  A gear
without wedge data (the QKX-100 has no public wedge description) gets a main spring
inferred from its loading curve with the other gear's wedge:
``F_s = f_l (tan(theta) - h1) / tan(theta)``, and the unit has that wedge's law.

Two wedge gears of different types (different names) keep each its own law
(``theta``, ``h1``, ``h2``, ``h3`` and ``rear_theta``, ``rear_h1``, ... of the unit,
components.draft_gears.wedge_spring_gear): the unit's loading and unloading forces are
``F_s / (1 -/+ q)`` with ``q`` the mean of the two gears' ``mu / tan(theta)``.  Eq 7
gives each gear's spring force ``F (1 -/+ mu_i / tan(theta_i))`` at the unit's force
``F``, linear in ``mu_i / tan(theta_i)``, so the mean is exact for two gears with the
same main spring (differing in friction) and an approximation otherwise (it weighs
the two gears' friction equally where the softer gear strokes more).  The law is
symmetric in the two gears: the unit does not depend on which gear is ahead.

The friction law's ``v`` (eq 8) is the stroke rate of *one* gear, while the unit's
stroke rate is the sum of both gears' rates: the unit therefore uses ``h3 / 2``
(exact for identical gears, each stroking at half the unit's rate; for different
gears, half the unit's rate is their mean rate).  An ``h3`` passed as a keyword is
the unit's own coefficient and is used as it is.

Orientation: ``flange_b`` goes on the vehicle ahead (its ``rear``), ``flange_a`` on the
vehicle behind (its ``front``), so that ``f`` is the tension.  The unit's flanges are
also reachable as ``unit.ahead`` and ``unit.behind``; wiring ``flange_a`` to a
vehicle's rear or ``flange_b`` to a vehicle's front (the force would come out with the
opposite sign) is refused by ``connect`` with an error naming both flanges.
"""

from ltdmodel.components.draft_gears import registry
from ltdmodel.components.draft_gears.series import series_curve
from ltdmodel.components.vehicles.vehicle import Vehicle

from ltdmodel.errors import ModelError
from ltdmodel.modelling.instances import instance_of

__all__ = ["Coupling", "coupling_like", "series_curve"]


def Coupling(name, front, rear, model="wedge", gap=0.010, friction=None,  # noqa: N802
             **kw):
    """The unit of one connection.  front, rear: catalogue data of the gears of the
    vehicle ahead and behind; model: a registered gear model
    (components.draft_gears.registry: 'lookup', eqs 3-5; 'wedge', eqs 6-8; 'elastic');
    gap: total coupler slack (m, Table 2: 10 mm); friction: for a model with per-type
    parameters (the wedge's), {gear type name: {"theta": ..., "h1": ..., "h2": ...,
    "h3": ...}} (values or shared parameter symbols, any subset) for the gears of those
    types instead of the catalogue's (module docstring: two types in one unit).  Keyword
    arguments go to the gear (e.g. shared parameter symbols h1=... for the unit's own law,
    smoothing widths).  Returns the model's unit (a LookupTableGear, WedgeSpringGear,
    ...): flange_a on the vehicle behind, flange_b on the vehicle ahead, so that s_rel is
    the elongation and f the tension."""
    cls = registry.model_class(model, f"Coupling '{name}'", what="model")
    registry.check_kinds(cls, front, rear, f"Coupling '{name}'")
    kw.setdefault("gap", gap)
    return _oriented(cls.couple(name, front, rear, friction, **kw))


def coupling_like(unit, name):
    """The unit that ``Coupling(name, ...)`` would build from the arguments that built
    ``unit``, bound to ``unit`` as its prototype (ltdmodel.modelling.instances: its
    declarations on fresh symbols by one Function call, not built again in Python): for a
    train's couplings between vehicles of the same gear types."""
    return _oriented(instance_of(unit, name))


def _oriented(unit):
    """Mark the unit's flanges so that connect() refuses the wrong vehicle side."""
    for fl, wrong, right, label in ((unit.flange_b, "front", "rear", "ahead"),
                                    (unit.flange_a, "rear", "front", "behind")):
        def check(flanges, fl=fl, wrong=wrong, right=right, label=label):
            for other in flanges:
                if isinstance(other.owner, Vehicle) and other.name == wrong:
                    raise ModelError(
                        f"Coupling '{unit.name}': {fl.name} faces the vehicle {label} and "
                        f"goes on its '{right}' flange, not on '{other.path}' (wired this "
                        f"way the coupler force would have the wrong sign); connect "
                        f"(vehicle_ahead.rear, unit.flange_b) and (unit.flange_a, "
                        f"vehicle_behind.front)")
        fl.check_connection = check
    unit.__dict__["ahead"], unit.__dict__["behind"] = unit.flange_b, unit.flange_a
    return unit
