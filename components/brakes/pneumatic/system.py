"""PneumaticBrakeSystem: a train's pneumatic brake wired from its parts, vehicle by vehicle
(so that the Jacobian stays banded), by components.train.train.Train with
``brake="pneumatic"``.

Per vehicle k (head first): the brake-pipe length ``bp{k}`` (a PipeSegment of the vehicle's
length over its couplers, ``cells_per_vehicle`` cells, its branch volume in ``V_b``), its
port_b joined to the next segment's port_a: the hoses and open angle cocks between two
vehicles are part of that length (the AAR 1 3/8-in. hose's bore, 34.9 mm, is near the
1 1/4-in. pipe's 32.5 mm), their local losses are not modelled.  Measured (5 wagons,
30 s of service): the hoses as a one-cell pipe of their own doubled IDAS's steps (its small
volume between two cells rings at ~40 Hz), and as an orifice they made each connection an
algebraic pressure on which IDAS's corrector failed at the studies' tolerances; the head's
segment closed at its port_a by the front angle cock, its dead end (``HEAD_VOLUME``, the
front hose) lumped into the first cell (PipeSegment's ``closed_a``; as a Volume of its own on
port_a the 0.5 l rang against the first cell at ~35 Hz for the whole run and cost the
212-vehicle full-service stop 1.9x the steps, docs/architecture.md section 5); the pipe is
closed at the tail's port_b.  At each vehicle's node (its
segment's port_b): a wagon's brake ``brk{k}`` (wagon_brake.py), the master's and each
remote's brake valve ``abv{k}`` (brake_valve.py, the remote ``slave_lag`` late), with
``loco_brake=True`` each locomotive's own brake ``lbrk{k}`` (loco_brake_valve.py), with a
``pipe_leakage`` above 0 each vehicle's leak ``leak{k}`` (pipe_leak.py) and, on the last
vehicle, the tail device's vent valve ``tail_valve`` (tail_vent.py).  The handle
``handle`` (handle.py) turns the brake commands into the valves' commanded reduction and
emergency position.

The vehicles' pipe segments (by length; the head's is built), leaks (by length) and wagon
brakes (by brake type, the composite with its parts) are built from equal arguments, the
train-wide symbols of ``P`` and numbers: the first of each is built, the others are bound
to it (ltdmodel.modelling.instances; the same model, tests/modelling/test_instances.py),
each segment's joint then made on its own equations.

The layout of the states: the compiler keeps the order in which the components are added,
and csparse, IDAS's linear solver here, factorises the Newton matrix in that order.  Per
vehicle the wagon brake comes first, then its pipe segment, the coupling ahead and the
vehicle's body (Train adds them so): the brake's states are eliminated before the pipe node
they all read, which halves the LU's fill against the order body, pipe, brake, coupling
(212 vehicles: 20,238 against 39,066 for 13,064 non-zeros; COLAMD 22,554;
docs/architecture.md section 5).
"""

import math
import types

from ltdmodel.components.brakes.pneumatic.brake_valve import (
    BRAKE_VALVE_PARAMETERS,
    AutomaticBrakeValve,
)
from ltdmodel.components.brakes.pneumatic.distributor_valve import (
    ACCELERATED_RELEASE_PARAMETERS,
    VALVE_PARAMETERS,
)
from ltdmodel.components.brakes.pneumatic.handle import BrakeValveHandle
from ltdmodel.components.brakes.pneumatic.loco_brake_valve import LocoAirBrake
from ltdmodel.components.brakes.pneumatic.pipe_leak import PipeLeak
from ltdmodel.components.brakes.pneumatic.tail_vent import TailVentValve
from ltdmodel.components.brakes.pneumatic.wagon_brake import WagonAirBrake

from ltdmodel.errors import ModelError
from ltdmodel.modelling.instances import Prototypes
from ltdmodel.modelling.pneumatic.air import P_ATM
from ltdmodel.modelling.pneumatic.pipe import THERMAL_LAWS, PipeSegment, join

#: cells of brake pipe per vehicle: one, for issue 22's emergency cost target (2,744 states
#: on the 1+1 train instead of 3,380).  Against 4 cells (benchmarks/results/
#: pipe_cells_convergence.json) it moves the 1+1 train's distances by at most 0.2 %, the
#: full-service peak -0.1 %, the waves -0.4 %, the emergency peak +1.7 % and the cylinders'
#: half-time spreads (1+1 and the 30-car train) up to 2.2 %: about the ~2 % a full-service
#: peak carries at the studies' tolerances (docs/validation.md "Rerun at BDF order 2"), the
#: rest well inside it.  First order in the cell length (docs/architecture.md section 5,
#: "Cells per vehicle"); cells_per_vehicle gives a finer pipe
CELLS_PER_VEHICLE = 1
#: the brake pipe's thermal law (PipeSegment's ``thermal``; docs/validation.md, "The pipe's
#: thermodynamics"): "heat-transfer", each cell's gas temperature a state exchanging heat
#: with the wall, the most complete of the three laws and the one of them that validates
#: (emergency wave inside 250-300 m/s); "polytropic" with the catalogue's
#: pipe_polytropic_exponent (1, the isothermal gas) and n = 1.4 are the options measured
PIPE_THERMAL = "heat-transfer"
#: IDAS options of a train with the pneumatic brake (its Model's solver_defaults; a
#: caller's options override them).  BDF order at most 2: orders 3-5 are not A-stable, and
#: the pipe's acoustic modes are weakly damped (the emptied pipe rings in an emergency):
#: at orders up to 5 the emergency's step count was bimodal, about 15,500 or 17,600 steps
#: by rounding, at order 2 16,700-17,000 at four starting speeds and the run 16-25 % cheaper;
#: against a run at 100x tighter tolerances its errors are order 5's within 0.25 % of the value
#: (benchmarks/results/bdf_order_accuracy.txt, docs/validation.md "Rerun at BDF order 2")
SOLVER_DEFAULTS = types.MappingProxyType({"max_multistep_order": 2})
#: m^3: the head's closed front hose (the dead end before the first segment)
HEAD_VOLUME = 0.5e-3
#: the cylinder's keywords from the train-wide parameters
CYLINDER_FROM_TRAIN = {"dead_volume": "cylinder_dead_volume", "stroke": "cylinder_stroke",
                       "spring_preload": "cylinder_spring_preload",
                       "spring_rate": "cylinder_spring_rate"}
SHOE_KEYS = ("friction_k", "friction_a", "friction_b", "brake_scale", "brake_speed_width")


class PneumaticBrakeSystem:
    """Builds the pneumatic brake into ``train`` (a Component): P: the train's parameter
    symbols (the pneumatic ones of components.brakes.pneumatic.data, pipe_pressure, the
    shoe law's, slave_lag and tail_lag where present); pipe_pressure: its number (Pa,
    gauge); commands, times, reductions: the brake commands and their parameters;
    s_head: the head position state; cells: cells per vehicle; thermal: the pipe's thermal
    law (PIPE_THERMAL, THERMAL_LAWS)."""

    def __init__(self, train, P, pipe_pressure, commands, times, reductions, s_head,
                 cells=CELLS_PER_VEHICLE, thermal=PIPE_THERMAL):
        if isinstance(cells, bool) or not isinstance(cells, int) or cells < 1:
            raise ModelError(f"Train '{train.name}': cells_per_vehicle must be a whole number "
                             f">= 1, got {cells!r}")
        if thermal not in THERMAL_LAWS:
            raise ModelError(f"Train '{train.name}': pipe_thermal must be one of "
                             f"{', '.join(THERMAL_LAWS)}, got {thermal!r}")
        self.train, self.P, self.cells, self.thermal = train, P, cells, thermal
        self.p0 = P_ATM + float(pipe_pressure)
        self.handle = train.add(BrakeValveHandle(
            "handle", commands, times, reductions, pipe_pressure=P["pipe_pressure"],
            head_position=s_head))
        self.segments, self.valves, self.leaks, self.node = [], [], [], None
        self.length, self._waiting = None, []
        # the vehicles' pipe segments, leaks and wagon brakes of equal arguments (the
        # train-wide symbols of P and numbers): one built, the others bound to it
        self._prototypes = Prototypes()

    def add_pipe(self, k, length):
        """The brake-pipe length of vehicle k (1-based) and its hose to the one ahead."""
        P = self.P
        head = self.node is None  # the front angle cock closes the pipe (module docstring)
        self.length = max(float(length), 1.0)  # m, the last segment's
        polytropic = self.thermal == "polytropic"
        seg = self.train.add(self._prototypes.build(
            None if head else ("pipe", self.length), f"bp{k}", lambda: PipeSegment(
                f"bp{k}", self.length, P["pipe_diameter"], cells=self.cells,
                p0=self.p0, V_b=P["branch_volume"], closed_a=head, thermal=self.thermal,
                polytropic_exponent=P["pipe_polytropic_exponent"] if polytropic else None,
                V_a=HEAD_VOLUME if head else 0.0)))
        if not head:  # the hoses and open angle cocks: the pipe runs on (module docstring)
            join(self.train, self.segments[-1], seg)
        self.segments.append(seg)
        self.node = seg.port_b
        for port in self._waiting:  # the wagon brake added before its pipe
            self.train.connect(self.node, port)
        self._waiting = []
        return seg

    def add_leak(self, k):
        """Vehicle k's pipe leakage ``leak{k}`` at its node (add_pipe first): the
        train-wide ``pipe_leakage`` rate of its own pipe length and branch volume."""
        P, length = self.P, self.length
        leak = self.train.add(self._prototypes.build(
            ("leak", length), f"leak{k}", lambda: PipeLeak(
                f"leak{k}", rate=P["pipe_leakage"], p_charged=self.p0,
                volume=math.pi / 4 * P["pipe_diameter"] ** 2 * length + P["branch_volume"])))
        self.train.connect(self.node, leak.port)
        self.leaks.append(leak)
        return leak

    def add_wagon_brake(self, k, brake):
        """The wagon brake of vehicle k, connected to its pipe node by the add_pipe(k, ...)
        that follows (the layout of the states: module docstring)."""
        P = self.P
        values = {key: P[key] for key in VALVE_PARAMETERS if key != "first_stage_pressure"}
        values["first_stage_pressure"] = P["emergency_first_stage"]
        if brake.accelerated_release:  # the vehicle type's valve has it (catalogue)
            values.update({key: P[key] for key in ACCELERATED_RELEASE_PARAMETERS})
        values.update({key: P[name] for key, name in CYLINDER_FROM_TRAIN.items()})
        values.update({key: P[key] for key in SHOE_KEYS})
        b = self.train.add(self._prototypes.build(
            ("wagon brake", id(brake)), f"brk{k}", lambda: WagonAirBrake(
                f"brk{k}", brake=brake, pipe_pressure=P["pipe_pressure"], p0=self.p0,
                aux_volume=P["aux_volume"], emergency_volume=P["emergency_volume"],
                quick_service_volume=P["quick_service_volume"], **values)))
        self._waiting.append(b.pipe_port)
        return b

    def add_brake_valve(self, k, lag):
        """A locomotive's automatic brake valve at vehicle k's node, ``lag`` s late."""
        h = self.handle
        v = self.train.add(AutomaticBrakeValve(
            f"abv{k}", reduction=h.reduction(lag), emergency=h.emergency(lag),
            pipe_pressure=self.P["pipe_pressure"], p0=self.p0,
            **{key: self.P[key] for key in BRAKE_VALVE_PARAMETERS}))
        self.train.connect(self.node, v.pipe)
        self.valves.append(v)
        return v

    def add_loco_brake(self, k, independent, sized=None, **position):
        """The locomotives' own brake ``lbrk{k}`` of vehicle k at its node (loco_brake=True):
        its relay valve from the main reservoir following the local pipe and the
        independent commands [(time, pressure), ...] or (position, pressure, True);
        sized: the locomotive type's own parameters (gain, bail-off, automatic maximum);
        position: head_position (m) and position_width (m) for commands by position."""
        kw = {q: self.P[q] for q in LocoAirBrake.train_parameters}
        kw.update(sized or {})
        lb = self.train.add(LocoAirBrake(f"lbrk{k}", independent=independent, **position,
                                         **kw))
        self.train.connect(self.node, lb.pipe)
        return lb

    def add_tail_vent(self, venting, lag):
        """The tail device's vent valve at the last node, if its catalogue entry vents."""
        if venting == "none":
            return None
        h = self.handle
        t = self.train.add(TailVentValve(
            "tail_valve", venting=venting, emergency=h.emergency(lag), reduction=h.reduction(lag),
            pipe_pressure=self.P["pipe_pressure"], vent=self.P["tail_vent"],
            Cd=self.P["valve_Cd"]))
        self.train.connect(self.node, t.pipe)
        return t

    def pipe_pressure_names(self):
        """The pipe-node pressure of every vehicle (absolute, Pa): ``bp{k}.p{cells}``."""
        return [f"{s.name}.p{self.cells}" for s in self.segments]
