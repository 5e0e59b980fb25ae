"""DistributorValve: a wagon's 120-type distributor (control) valve, its service portion
(main piston, graduating valve, quick service) and its emergency portion (quick-action
chamber, emergency piston, vent valve), between the brake pipe and the wagon's auxiliary
reservoir, emergency reservoir, quick-service volume and brake cylinder.

Ports (``m_flow`` into the valve, absolute pressures): ``pipe`` (at the vehicle's brake-pipe
node, through the branch pipe), ``aux``, ``er`` (emergency reservoir), ``cyl`` (brake
cylinder), ``qs`` (quick-service volume).  Every path is the domain's isentropic orifice law
``F(p_up, p_down, d)`` (components.brakes.pneumatic.laws.flow) times a smooth opening:

main piston ``x`` (state, 1 = release and charging, 0 = application), moved by the pipe
minus auxiliary-reservoir pressure ``dp = p_pipe - p_aux``:

    dx/dt = rate [ step(dp - release_sensitivity) (1 - x) - step(-dp - service_sensitivity) x
                   + x (1 - x) (x - 1/2) ]                    (laws.latch_rate)

* release (x = 1): the charging choke ``pipe -> aux`` (both ways: a slow pipe leak drains
  the reservoir back into the pipe instead of applying: the valve's stability), the
  emergency reservoir's charging choke ``pipe -> er``, the cylinder exhaust ``cyl -> air``;
* service (x = 0): the service port ``aux -> cyl``, opened by the graduating valve as
  ``opening(p_aux - p_pipe - lap_crack, lap_span)``: it laps (closes) when the reservoir
  has fallen to the pipe, so the cylinder holds ``pV``-balance of the reduction; quick
  service ``pipe -> qs`` while the cylinder is below ``quick_service_limit`` (the local
  reduction that speeds the wave along), the quick-service volume bleeding to the air
  through a small choke;
* emergency portion: the quick-action chamber (volume ``qac_volume``, state ``p_qac``) is
  charged from the pipe through the choke ``qac_choke``; a slow (service) drop leaves it a
  few kPa above the pipe, a fast (emergency) one by more than ``emergency_sensitivity``,
  which moves the emergency piston ``e`` (state, latched as x):

    de/dt = rate [ step(p_qac - p_pipe - emergency_sensitivity) (1 - e)
                   - step(p_pipe - p_qac - emergency_reset) e + e (1 - e) (e - 1/2) ]

  e opens the vent valve ``pipe -> air`` (the local emergency vent that carries the wave),
  the first-stage port ``aux -> cyl`` until the cylinder reaches ``first_stage_pressure``
  (the fast first stage), and the emergency reservoir's feed ``er -> cyl`` (the slower
  second stage through its limiting choke).  The release of an emergency (the pipe
  recharged above the chamber by ``emergency_reset``) resets e.
  Where the chamber's air goes in a service reduction (back into the pipe through the
  charging choke here, or to the air through a breather opened by the emergency piston's
  service movement, as the AB/ABD family was thought to do) was searched for and not found
  in a public source: US Army TM 55-203 (AB control valve) lists six chokes in the emergency
  portion without their paths in the pages found; US 3,967,864 charges the chamber "at a
  controlled rate from the brake pipe" through a poppet valve that a stabilizing spring holds
  open in the normal position; US 4,067,624 moves the emergency slide valve to a service
  position on a service reduction; the 120 valve's course notes (Zhengzhou Railway
  Vocational College, task 6) put the chamber (紧急室) above the emergency piston and the
  pipe below it, with a stabilizing spring.  None says where the chamber vents, so the model
  keeps the one two-way choke (docs/parameters.md, "The pneumatic brake");
* accelerated release (``accelerated_release=True``, the catalogue's
  ``[TYPE.brake] accelerated_release``: the 120 valve; the AB family's "rapid recharge",
  in which the emergency reservoir, still fully charged after a service application, raises
  the pipe as the release begins: US Army TM 55-203, AB-1-B brake): while the main piston
  is in release and the cylinder still above ``accelerated_release_limit`` (gauge; the
  cylinder pressure holds the path open, the valve's release having just begun), the
  emergency reservoir vents into the local pipe through ``accelerated_release_choke`` and
  a check valve (``er -> pipe`` only, open over ``CHECK_SPAN``): the local rise that speeds
  the release wave along the train.
  Without the emergency-reservoir charging choke the reservoir and a closed pipe equalise
  on their p V balance (tests/components/test_pneumatic_release.py).

Parameters: diameters (m) of every choke and port, ``qac_volume`` (m^3), the sensitivities
(Pa), ``Cd`` (-); ``piston_rate`` (1/s).  Sources and values: brake.toml [pneumatic],
docs/parameters.md.  Gauge pressures only in outputs, named so.
"""

from ltdmodel.components.brakes.command_pipe import step
from ltdmodel.components.brakes.pneumatic.laws import flow, latch_rate, opening

from ltdmodel.modelling.component import Component, der
from ltdmodel.modelling.pneumatic.air import P_ATM, P_NOMINAL, R_AIR, T_AIR
from ltdmodel.modelling.pneumatic.port import FluidPort

#: the valve's parameters: name -> (unit, description, lower bound)
VALVE_PARAMETERS = {
    "charging_choke": ("m", "auxiliary-reservoir charging choke diameter", 0.0),
    "er_charging_choke": ("m", "emergency-reservoir charging choke diameter", 0.0),
    "service_port": ("m", "service port (aux -> cylinder) diameter", 0.0),
    "first_stage_port": ("m", "emergency first-stage port (aux -> cylinder) diameter", 0.0),
    "emergency_feed_choke": ("m", "emergency-reservoir feed (-> cylinder) choke diameter", 0.0),
    "exhaust_choke": ("m", "brake-cylinder exhaust choke diameter", 0.0),
    "quick_service_choke": ("m", "quick-service choke (pipe -> quick-service volume)", 0.0),
    "quick_service_bleed": ("m", "quick-service volume bleed choke diameter", 0.0),
    "qac_choke": ("m", "quick-action chamber charging choke diameter", 0.0),
    "vent_valve": ("m", "emergency vent valve diameter", 0.0),
    "qac_volume": ("m^3", "quick-action chamber volume", 0.0),
    "service_sensitivity": ("Pa", "aux above pipe that moves the main piston to service", 0.0),
    "release_sensitivity": ("Pa", "pipe above aux that moves the main piston to release", 0.0),
    "lap_crack": ("Pa", "aux above pipe at which the graduating valve laps", 0.0),
    "lap_span": ("Pa", "opening range of the graduating valve", 0.0),
    "quick_service_limit": ("Pa", "cylinder pressure (gauge) that ends quick service", 0.0),
    "emergency_sensitivity": ("Pa", "chamber above pipe that triggers emergency", 0.0),
    "emergency_reset": ("Pa", "pipe above chamber that resets the emergency piston", 0.0),
    "first_stage_pressure": ("Pa", "cylinder pressure (gauge) ending the first stage", 0.0),
    "valve_Cd": ("-", "discharge coefficient of the valve's chokes and ports", 0.0),
    "piston_rate": ("1/s", "rate of the main and emergency pistons' travel", 0.0),
}
#: the accelerated release's parameters (present with ``accelerated_release=True``)
ACCELERATED_RELEASE_PARAMETERS = {
    "accelerated_release_choke": ("m", "accelerated release (emergency reservoir -> pipe) "
                                  "choke diameter", 0.0),
    "accelerated_release_limit": ("Pa", "cylinder pressure (gauge) below which the "
                                  "accelerated release closes", 0.0),
}
#: Pa: the opening range of the accelerated release's check valve (er above pipe)
CHECK_SPAN = 2e3
#: Pa: the rounding of the pistons' thresholds (a tenth of the smallest sensitivity)
SWITCH_WIDTH = 500.0


class DistributorValve(Component):
    """Keyword numbers or shared parameter symbols: every key of VALVE_PARAMETERS (and of
    ACCELERATED_RELEASE_PARAMETERS with accelerated_release=True); p0 (Pa, absolute): the
    charged pressure the valve starts at."""

    def __init__(self, name, *, p0, accelerated_release=False, **values):
        super().__init__(name)
        keys = dict(VALVE_PARAMETERS)
        if accelerated_release:
            keys.update(ACCELERATED_RELEASE_PARAMETERS)
        missing = sorted(set(keys) - set(values))
        unknown = sorted(set(values) - set(keys))
        if missing or unknown:
            raise TypeError(f"DistributorValve: missing {missing}, unknown {unknown}")
        P = {}
        for key, (unit, desc, low) in keys.items():
            P[key] = self.parameter(key, values[key], unit, desc, lower=low)
        ports = {n: self.add_connector(FluidPort, n, d) for n, d in (
            ("pipe", "the brake pipe (branch pipe)"), ("aux", "auxiliary reservoir"),
            ("er", "emergency reservoir"), ("cyl", "brake cylinder"),
            ("qs", "quick-service volume"))}
        pp, pa, pe, pc, pq = (ports[n].p for n in ("pipe", "aux", "er", "cyl", "qs"))
        Cd, w = P["valve_Cd"], SWITCH_WIDTH
        x = self.state("x", 1.0, "-", "main piston: 1 release and charging, 0 application")
        e = self.state("e", 0.0, "-", "emergency piston: 1 in emergency")
        p_qac = self.state("p_qac", p0, "Pa", "quick-action chamber pressure (absolute)",
                           nominal=P_NOMINAL)
        dp = pp - pa
        self.equation(der(x) == latch_rate(step(dp - P["release_sensitivity"], w),
                                           step(-dp - P["service_sensitivity"], w), x,
                                           P["piston_rate"]))
        self.equation(der(e) == latch_rate(
            step(p_qac - pp - P["emergency_sensitivity"], w),
            step(pp - p_qac - P["emergency_reset"], w), e, P["piston_rate"]))
        m_qac = flow(pp, p_qac, P["qac_choke"], Cd)
        self.equation(der(p_qac) == R_AIR * T_AIR / P["qac_volume"] * m_qac)
        cyl_gauge = pc - P_ATM
        charge = x * flow(pp, pa, P["charging_choke"], Cd)
        er_charge = x * flow(pp, pe, P["er_charging_choke"], Cd)
        service = (1 - x) * opening(pa - pp - P["lap_crack"], P["lap_span"], w / 5) \
            * flow(pa, pc, P["service_port"], Cd)
        first = e * (1 - step(cyl_gauge - P["first_stage_pressure"], 5 * w)) \
            * flow(pa, pc, P["first_stage_port"], Cd)
        er_feed = e * flow(pe, pc, P["emergency_feed_choke"], Cd)
        exhaust = x * flow(pc, P_ATM, P["exhaust_choke"], Cd)
        quick = (1 - x) * (1 - step(cyl_gauge - P["quick_service_limit"], 5 * w)) \
            * flow(pp, pq, P["quick_service_choke"], Cd)
        bleed = flow(pq, P_ATM, P["quick_service_bleed"], Cd)
        vent = e * flow(pp, P_ATM, P["vent_valve"], Cd)
        accel = 0.0
        if accelerated_release:  # er -> pipe while the released cylinder is still applied
            accel = x * step(cyl_gauge - P["accelerated_release_limit"], 5 * w) \
                * opening(pe - pp, CHECK_SPAN, CHECK_SPAN / 10) \
                * flow(pe, pp, P["accelerated_release_choke"], Cd)
        self.equation(ports["pipe"].m_flow == charge + er_charge + quick + m_qac + vent - accel)
        self.equation(ports["aux"].m_flow == -charge + service + first)
        self.equation(ports["er"].m_flow == -er_charge + er_feed + accel)
        self.equation(ports["cyl"].m_flow == -(service + first + er_feed) + exhaust)
        self.equation(ports["qs"].m_flow == -quick + bleed)
        self.output("vent_flow", vent, "kg/s", "emergency vent flow to the air")
        self.output("quick_service_flow", quick, "kg/s", "quick-service flow from the pipe")
        self.output("service_flow", service + first, "kg/s", "aux -> cylinder")
        self.output("emergency_feed_flow", er_feed, "kg/s", "emergency reservoir -> cylinder")
        self.output("exhaust_flow", exhaust, "kg/s", "cylinder exhaust to the air")
        if accelerated_release:
            self.output("accelerated_release_flow", accel, "kg/s",
                        "emergency reservoir -> pipe (accelerated release)")
        self.output("vented", vent + exhaust + bleed, "kg/s", "flow to the air")
        self.ports = ports
        self.x, self.e = x, e
