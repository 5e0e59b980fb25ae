"""PneumaticCylinder: a wagon's brake cylinder as a volume whose piston travels against its
return spring, and the tread-brake force of its pressure.

Piston travel ``s`` (m), quasi-static (the piston's mass is negligible against the spring
and the air): the piston leaves its stop when the air's force overcomes the spring's
preload, and stops at full travel ``stroke`` (the shoes on the wheels):

    s = stroke clamp((A (p - p_atm) - F0) / (k stroke)),   clamp = 0 below 0, 1 above 1,
        rounded over 2 % of the stroke (softplus)
    V = V_dead + A s                                       (gas volume)
    d(p V)/dt = R T port.m_flow   ->   (V + p dV/dp) der(p) = R T port.m_flow   (isothermal)

with ``A`` the piston area of the vehicle's cylinders (catalogue [C80.brake]), ``V_dead``
the clearance volume (pipe from the valve included).  The shoe force is today's law
(components.brakes.brake_cylinder.tread_brake_force) of the gauge pressure:
``K = brake_scale * total_shoe_force(p - p_atm)``; the return spring's force is in the
rigging efficiency, as in the calibrated brake, so that both brakes give the same force at
the same cylinder pressure.  A vehicle type with its own rigging (an efficiency table, a
return spring) or shoe friction law gets the calibrated brake's law of it
(components.brakes.rigging.shoe_force and brake_force, its corners smoothed over
RIGGING_WIDTH): the same force at the same pressure again.  The piston's travel and the
gas volume stay those of the train-wide ``spring_preload`` and ``spring_rate``.

State ``p`` (Pa, absolute, nominal 1e5).  Parameters: ``dead_volume`` (m^3), ``stroke`` (m),
``spring_preload`` (N), ``spring_rate`` (N/m), and the shoe law's ``friction_k``,
``friction_a``, ``friction_b``, ``brake_scale``, ``brake_speed_width``.  Outputs:
``gauge`` (Pa), ``travel`` (m), ``volume`` (m^3), ``mass`` (kg), ``shoe_force``, ``force`` (N).
"""

import casadi as ca
from ltdmodel.components.brakes.rigging import brake_force, shoe_force, tread_brake_force

from ltdmodel.modelling.component import Component, der
from ltdmodel.modelling.pneumatic.air import P_ATM, P_NOMINAL, R_AIR, T_AIR
from ltdmodel.modelling.pneumatic.port import FluidPort
from ltdmodel.modelling.smooth import softplus

#: relative rounding of the piston's two stops (of the stroke)
TRAVEL_WIDTH = 0.02
#: Pa: the smoothing of a type's own rigging law (its spring's bearing point, its efficiency
#: table), the calibrated BrakeCylinder's default pressure_width
RIGGING_WIDTH = 1e3


class PneumaticCylinder(Component):
    """brake: the catalogue's WagonBrake (piston area, rigging); numbers or shared symbols:
    dead_volume (m^3), stroke (m), spring_preload (N), spring_rate (N/m), friction_k (-),
    friction_a (km/h), friction_b (-), brake_scale (-), brake_speed_width (m/s)."""

    def __init__(self, name, *, brake, dead_volume, stroke, spring_preload, spring_rate,
                 friction_k, friction_a, friction_b, brake_scale, brake_speed_width):
        super().__init__(name)
        Vd = self.parameter("dead_volume", dead_volume, "m^3", "clearance volume", lower=0.0)
        stroke = self.parameter("stroke", stroke, "m", "full piston travel", lower=0.0)
        F0 = self.parameter("spring_preload", spring_preload, "N",
                            "return spring force at the piston's stop", lower=0.0)
        k = self.parameter("spring_rate", spring_rate, "N/m", "return spring rate", lower=0.0)
        fk = self.parameter("friction_k", friction_k, "-", "shoe friction", lower=0.0)
        fa = self.parameter("friction_a", friction_a, "km/h", "shoe friction", lower=1e-3)
        fb = self.parameter("friction_b", friction_b, "-", "shoe friction", lower=0.0)
        scale = self.parameter("brake_scale", brake_scale, "-", "shoe force scale", lower=0.0)
        w = self.parameter("brake_speed_width", brake_speed_width, "m/s",
                           "speed below which the brake force fades", lower=1e-9)
        area = brake.cylinders * brake.cylinder_area  # m^2, catalogue
        self.gain = brake.total_shoe_force(1.0)  # m^2: total shoe force per Pa (catalogue)
        port = self.add_connector(FluidPort, "port", "the valve's cylinder port",
                                  sets="pressure")
        fl = self.add_flange("flange", "on the vehicle body")
        p = self.state("p", P_ATM, "Pa", "brake-cylinder pressure (absolute)",
                       nominal=P_NOMINAL)
        y = (area * (p - P_ATM) - F0) / (k * stroke)
        travel = stroke * (softplus(y, TRAVEL_WIDTH) - softplus(y - 1, TRAVEL_WIDTH))
        V = Vd + area * travel
        dV_dp = ca.jacobian(V, p)
        self.equation(port.p == p)
        self.equation(der(p) == R_AIR * T_AIR * port.m_flow / (V + p * dV_dp))
        gauge = p - P_ATM
        if brake.plain_rigging and brake.friction.is_default:  # the validated law
            K = scale * self.gain * gauge
            Fb = tread_brake_force(fl.v, K, fk, fa, fb, w)
        else:  # the type's own rigging or friction law (components.brakes.rigging)
            K = scale * shoe_force(brake, gauge, RIGGING_WIDTH)
            Fb = brake_force(fl.v, K, brake.friction, fk, fa, fb, w)
        self.equation(fl.f == Fb)
        self.output("gauge", gauge, "Pa", "brake-cylinder pressure (gauge)")
        self.output("travel", travel, "m", "piston travel")
        self.output("volume", V, "m^3", "gas volume")
        self.output("mass", p * V / (R_AIR * T_AIR), "kg", "mass of air")
        self.output("shoe_force", K, "N", "total shoe force")
        self.output("force", Fb, "N", "brake force (retarding, positive opposes motion)")
        self.port, self.flange, self.p, self.force = port, fl, p, Fb
