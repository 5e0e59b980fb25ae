"""Convective heat transfer between a pipe's gas and its wall: one smooth Nusselt number
from laminar to turbulent flow (used by pipe.py's ``thermal="heat-transfer"``).

* laminar, fully developed, constant wall temperature: ``Nu = 3.66`` (Incropera and DeWitt,
  Fundamentals of Heat and Mass Transfer, 6th ed., eq. 8.55; Shah and London 1978);
* turbulent: Dittus-Boelter, ``Nu = 0.023 Re^0.8 Pr^0.4`` (Incropera, eq. 8.60: the fluid
  heated by the wall, as an expanding brake pipe's gas is; Re > 10,000, 0.6 < Pr < 160);
* between the two, the VDI Heat Atlas (2nd ed., 2010, G1 section 4.2, Gnielinski) weights
  laminar at Re = 2,300 and turbulent at Re = 10^4; here the weight is one smooth step in
  ``ln Re``, ``w = (1 + tanh(3 ln(Re / Re_m) / ln(10^4 / Re_m))) / 2``, ``Re_m = sqrt(2,300 x
  10^4)`` = 4,796: w = 0.0025 at Re = 2,300, 0.9975 at 10^4, below 1e-29 at Re = 1 (a gas at
  rest has the laminar 3.66 to 1e-29), so ``Nu = (1 - w) 3.66 + w Nu_DB`` has no corner, as
  Churchill's friction factor (flow.py) has none.

``h = Nu k / D`` (W/(m^2 K)).  In a 32.5 mm brake pipe at 700 kPa: h = 2.9 W/(m^2 K) at
rest, the gas's thermal time constant ``rho cv D / (4 h)`` about 17 s (a pressure wave
arriving into still gas is nearly adiabatic); at a service flow of 0.05 kg/s (Re 1.1e5)
h = 170 W/(m^2 K), 0.3 s (a slow reduction is nearly isothermal).
"""

import math

import casadi as ca

from ltdmodel.modelling.pneumatic.air import K_AIR, PR_AIR

#: the laminar Nusselt number at constant wall temperature (fully developed)
NU_LAMINAR = 3.66
#: Reynolds numbers of the laminar and turbulent ends of the transition (VDI Heat Atlas)
RE_LAMINAR, RE_TURBULENT = 2300.0, 1e4


def turbulent_weight(Re):
    """The smooth weight of the turbulent law, 0 in laminar and 1 in turbulent flow."""
    Re_m = math.sqrt(RE_LAMINAR * RE_TURBULENT)
    return 0.5 * (1.0 + ca.tanh(3.0 * ca.log(Re / Re_m) / math.log(RE_TURBULENT / Re_m)))


def nusselt_number(Re, Pr=PR_AIR):
    """Nusselt number of a round pipe, laminar 3.66 to Dittus-Boelter (module docstring)."""
    w = turbulent_weight(Re)
    return (1.0 - w) * NU_LAMINAR + w * 0.023 * Re ** 0.8 * Pr ** 0.4


def heat_transfer_coefficient(Re, D, k=K_AIR, Pr=PR_AIR):
    """h = Nu k / D (W/(m^2 K)) of a pipe of inner diameter ``D`` (m) at Reynolds ``Re``."""
    return nusselt_number(Re, Pr) * k / D
