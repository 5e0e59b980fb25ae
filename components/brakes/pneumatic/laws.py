"""Smooth laws shared by the pneumatic brake's valves: a valve's opening, a piston's latch
and the orifice flow between two pressures.

* ``opening(y, span, width)``: the flow area of a valve over its full area as the pressure
  difference ``y`` (Pa) past its cracking point rises: 0 below 0, 1 above ``span``, linear
  between, the two corners rounded by ``width`` (softplus, as the domain's CheckValve);
* ``latch_rate(up, down, x, rate, hold)``: d x / dt of a piston ``x`` in [0, 1] driven to 1
  while ``up`` is 1 and to 0 while ``down`` is 1, and held where it is otherwise by the
  bistable term ``hold x (1 - x) (x - 1/2)`` (0 and 1 attract, the piston stays put between
  commands as a slide valve held by its friction does); no event, smooth;
* ``flow(p_a, p_b, d, Cd)``: the isentropic orifice law of the domain
  (ltdmodel.modelling.pneumatic.flow.isentropic_mass_flow, kg/s from a to b).
"""

import math

from ltdmodel.modelling.pneumatic.air import T_AIR
from ltdmodel.modelling.pneumatic.flow import isentropic_mass_flow
from ltdmodel.modelling.smooth import softplus

#: Pa: the linear core of every valve's square-root law (the domain's default)
DP_SMALL = 100.0


def opening(y, span, width):
    """0 for y << 0, y / span between, 1 for y >> span (corners rounded by width)."""
    return (softplus(y, width) - softplus(y - span, width)) / span


def latch_rate(up, down, x, rate, hold=1.0):
    """d x / dt of a two-position piston (module docstring); up, down in [0, 1]."""
    return rate * (up * (1 - x) - down * x + hold * x * (1 - x) * (x - 0.5))


def effective_area(d, Cd):
    """Cd pi d^2 / 4 (m^2)."""
    return Cd * math.pi / 4 * d * d


def flow(p_a, p_b, d, Cd, T=T_AIR):
    """Mass flow (kg/s) from p_a to p_b (Pa, absolute) through an orifice of diameter d."""
    return isentropic_mass_flow(p_a, p_b, effective_area(d, Cd), T, DP_SMALL)
