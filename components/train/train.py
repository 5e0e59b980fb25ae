"""Train: a composite of vehicles and couplings, with brake pipe, brakes, locomotives, track.

``Train.from_types(["HXD1"] + ["C80"] * 105 + ["HXD1"] + ["C80"] * 105 + ["TAIL"],
gear="wedge", v0=79.6 / 3.6)`` builds the paper's 1+1 train; ``Train.from_toml(path)``
the same from a consist file (components.data.consist).  Any number of wagons and
locomotives in any order.  Locomotive roles (components.train.spec.ROLES): the first
locomotive is the master; one coupled directly behind a locomotive is a trailing unit in
multiple with it (trainlined: the same command without lag, no brake-pipe venting of
its own); any other is a remote commanded by radio ``slave_lag`` late (distributed
power; "slave" is accepted as the older name).  A master or remote with its trailing
units is a *group* ("master", "remote1", "remote2", ... from the head), with its own
driving schedule if one is given (components.train.schedule).  A final ``"TAIL"`` (the
catalogue's ``train-tail-device``) is a controllable tail device on the last vehicle:
a brake-pipe device, not a vehicle.

``start``: "slack" (default; every coupler in the middle of its slack, the start of
the paper's validated studies) or "equilibrium" (each coupler stretched or bunched to
the force of the initial efforts, grade and resistance with the train accelerating as
one body at t = 0, solved on the model's own smoothed equations, components.train.equilibrium:
no start-up transient).  The equilibrium is a function of the parameter values:
``equilibrium_start(params)`` gives the start states for other values and
``simulate(params=)`` uses it.

``__init__`` builds the train in named steps, in this order: the options
(``_check_options``), the vehicles' types, masses, roles and positions (``_vehicles``),
the brake commands (``_checked_brake_commands``), the train-wide parameters
(``_declare_parameters``), the driving schedule (``_driving_schedule``), the brake pipe
(``_brake_pipe``), then per vehicle its body, brake, locomotive, track force and the
coupling ahead of it (``_vehicle``, ``_brake``, ``_locomotive``, ``_coupling``), and the
start.  The brake components name the train-wide parameters they take
(``train_parameters``); the gear models theirs (components.draft_gears.registry).

Children, in this order so that the Jacobian stays banded (``k`` = 1-based position
from the head): the brake pipe ``pipe``; then for each vehicle ``veh{k}`` (Vehicle),
``brk{k}`` (BrakeCylinder, wagons; its rigging and shoe friction the type's,
components.brakes.rigging), ``hbrk{k}`` (HandBrake, a vehicle with its hand brake
applied: ``hand_brakes=`` or ``VehicleSpec(hand_brake=True)``) or ``loco{k}``
(Locomotive), ``trk{k}``
(TrackForce, if the track is not level tangent) and the coupling ``cpl{k}`` behind it
(between ``veh{k}`` and ``veh{k+1}``; ``cpl{k}.f`` is its force, tension positive).
With ``replay=`` the head also has the servo ``replay`` (components.vehicles.replay, its
record's corners ``replay.corner{i}``).  On a route with curves the train has the lateral
outputs of components.train.lateral (``cpl{k}_angle``, ``cpl{k}_lateral``,
``veh{k}_LV``, ...; ``train.lateral`` lists them).

Train-wide quantities are parameters declared ONCE on the train and shared by every
component (sensitivities w.r.t. ``h1`` mean all couplings together):

* brake timing: ``t_brake`` (s), ``reduction`` (Pa), ``wave_speed`` (m/s),
  ``slave_lag`` (s), ``tail_lag`` (s), ``reduction_rate`` (Pa/s), ``quick_service``
  (Pa), ``quick_service_time`` (s), ``rate_length`` (m), ``rate_exponent``,
  ``reduction_width``, ``arrival_width``,
  ``ramp_width`` (s);
* cylinders and shoes: ``apply_time_constant``, ``release_time_constant`` (s),
  ``friction_k``, ``friction_a`` (km/h), ``friction_b``, ``brake_scale``,
  ``brake_speed_width`` (m/s);
* couplings: those the gear model takes (components.draft_gears.registry; a friction
  model all of them): ``gap`` (m), ``stick_damping`` (N s/m) and its saturation velocity
  ``stick_velocity`` (m/s), the smoothing widths
  ``stroke_width`` (m), ``force_width`` (N), ``velocity_width`` (m/s) and the model's
  per-type parameters, for the wedge model ``theta`` (rad), ``h1``, ``h2``, ``h3`` (s/m);
* locomotives: ``effort0`` and the command schedule ``effort_t{i}`` (s) or
  ``effort_x{i}`` (m, position commands), ``effort{i}`` (the remotes follow it
  ``slave_lag`` later), ``effort_ramp{i}`` (s or m, a ramped command's ramp; a ramp of
  the other kind than its trigger has a state ``ramp{i}_{group}``), ``ramp_rate`` (1/s),
  ``adhesion``.

Those that come from a catalogue type, the wedge law (``theta``, ``h1``, ``h2``,
``h3``) of each wedge gear type, the ``adhesion`` of each locomotive type and, with
``loco_brake``, its own brake's ``loco_brake_gain``, ``loco_bail_off`` and
``loco_auto_max`` (catalogue ``[TYPE.loco_brake]``, else the defaults), are one
parameter per type: the plain name when the train has one such type, else
``{type}.{name}`` for each (``MT-2.h1``, ``MT-2L.h1``; the plain name is then an error
naming the types); every coupling uses the law of its own gears (a unit of two types
has both, components.draft_gears.coupling), every locomotive its own adhesion.
``Train.typed_parameters``: {parameter: {type name: parameter name}}.

They are declared once in ``components.train.spec.TRAIN_PARAMETERS`` (default, unit, bounds,
consist key).  A parameter the train does not have (``h1`` on a lookup train,
``slave_lag`` without a remote, ``tail_lag`` without a tail device) is an error naming
it, as is a ``gear_options`` key that would shadow a train-wide parameter.

Brake commands (``brake_commands=[BrakeCommand(...), ...]``, components.train.brake_commands)
replace the single application: then ``t_brake`` and ``reduction`` are not declared, the
pipe is components.brakes.command_pipe (``pipe``), each wagon's ``brk{k}`` is a ControlValve
(components.brakes.control_valve: cylinder and auxiliary reservoir), and the parameters of
components.train.spec present "with commands" are declared; ``loco_brake=True`` adds each
locomotive's own brake ``lbrk{k}`` (components.brakes.loco_brake).  Without commands nothing of
this exists and the model is the validated single application.  Every train has the
energy outputs of components.train.energy.

The head's distance travelled ``s_head`` (m) is a state of the train (position
commands, the brake pipe); on a route each vehicle k has its own track position
``trk{k}.s``, a state integrated from its own speed, starting at ``s0 - offset_k``
(offset of its centre from the head's front, from the vehicle lengths), so that the
Jacobian stays banded (components.track).
"""

from dataclasses import replace

import casadi as ca
import numpy as np
from ltdmodel.components.brakes.brake_cylinder import BrakeCylinder
from ltdmodel.components.brakes.brake_pipe import BrakePipe
from ltdmodel.components.brakes.command_pipe import CommandedBrakePipe
from ltdmodel.components.brakes.control_valve import ControlValve
from ltdmodel.components.brakes.hand_brake import HandBrake
from ltdmodel.components.brakes.loco_brake import LocoBrake
from ltdmodel.components.brakes.pneumatic.system import (
    CELLS_PER_VEHICLE,
    PIPE_THERMAL,
    SOLVER_DEFAULTS,
    PneumaticBrakeSystem,
)
from ltdmodel.components.data import catalogue as cat
from ltdmodel.components.draft_gears import registry as gear_registry
from ltdmodel.components.draft_gears.coupling import Coupling, coupling_like
from ltdmodel.components.train.brake_commands import BrakeCommand, check_commands
from ltdmodel.components.train.energy import declare_energy_outputs
from ltdmodel.components.train.equilibrium import EquilibriumStart, static_stroke
from ltdmodel.components.train.lateral import declare_lateral_outputs
from ltdmodel.components.train.schedule import (
    POSITION_WIDTH,
    as_command,
    check_schedule,
    command_error,
    notch_effort,
)
from ltdmodel.components.train.spec import (
    ALIASES,
    BRAKE_MODELS,
    PARAMETERS,
    STICK_DAMPING,
    TOLERANCES,
    TRAIN_PARAMETERS,
    WHEN_MISSING,
    VehicleSpec,
    vehicle_mass,
)
from ltdmodel.components.vehicles.locomotive import Locomotive
from ltdmodel.components.vehicles.replay import HeadServo
from ltdmodel.components.vehicles.track import Track, TrackForce
from ltdmodel.components.vehicles.vehicle import Vehicle

from ltdmodel.errors import ModelError
from ltdmodel.modelling.collection import built_without_collection
from ltdmodel.modelling.component import Component, declared_parameter, der, time
from ltdmodel.modelling.instances import Prototypes
from ltdmodel.modelling.smooth import smooth_abs, softplus
from ltdmodel.modelling.templates import static_key

__all__ = ["ALIASES", "DEFAULTS", "STICK_DAMPING", "TOLERANCES", "Train", "VehicleSpec"]

#: default values (SI) of the train-wide parameters that are not in the catalogue
#: (components.train.spec.TRAIN_PARAMETERS; sources: docs/parameters.md)
DEFAULTS = {p.name: p.default for p in TRAIN_PARAMETERS if p.default is not None}

#: s: the Locomotive's default command_width, which position commands are scaled by
_COMMAND_WIDTH = 0.5
#: the locomotives' own-brake parameters that are one per locomotive type: parameter ->
#: field of the catalogue's LocoBrakeData
LOCO_BRAKE_TYPED = {"loco_brake_gain": "gain", "loco_bail_off": "bail_off",
                    "loco_auto_max": "auto_max"}
#: -: the smoothing of a ramp's two corners, in fractions of the ramp (its start is
#: 0.07 % of the step early, its end as much late)
RAMP_WIDTH = 1e-3
START = ("slack", "equilibrium")
#: coupling parameters a Train can give each coupling of its own (``individual=``): then
#: there is no train-wide one, and ``cpl{k}.gap``, ``cpl{k}.h1``, ... are the parameters
#: (per-wagon variation in sweeps: ``--dist "cpl*.h1=normal:0.32:0.01"``)
INDIVIDUAL = ("gap", *(p.name for _, p in gear_registry.type_parameters()))


class Train(Component):
    """vehicles: list of type names or VehicleSpec, head first; gear: a gear model of
    components.draft_gears.registry ('wedge', 'lookup', 'elastic'; each coupling uses it,
    or its fallback for gears it cannot couple: the wedge model's two gears without wedge
    data get the lookup model); v0: initial speed (m/s) of every vehicle; track: a Track
    (default level tangent); catalogue: a components.data.catalogue.Catalogue (default
    built-in; a user catalogue from load_catalogue() already contains the built-in entries);
    params: values (SI) of the train-wide parameters (see the module docstring);
    efforts: locomotive command schedule [(t s, effort), ...] for every group;
    schedule: commands (components.train.schedule.Command, dicts or (t, effort) pairs), by
    time or position, for every group or one; s0: initial track position of the head
    (m); start: "slack" or "equilibrium" (module docstring); gear_options: further
    keyword arguments of every coupling (e.g. tables="box"), not train-wide
    parameters; individual: names from INDIVIDUAL that each coupling declares as its own
    parameter (``cpl{k}.h1``) instead of one train-wide parameter; brake_commands: the
    driver's brake-valve schedule (components.train.brake_commands; default none: the single
    application at ``t_brake`` with ``reduction`` of components.brakes.brake_pipe, unchanged);
    loco_brake: give the locomotives their own air brake (components.brakes.loco_brake; with
    brake="pneumatic" components.brakes.pneumatic.loco_brake_valve; needs brake_commands);
    brake: "calibrated" (default; a consist file's default is its own, components.data.consist)
    or "pneumatic" (BRAKE_MODELS; the
    pneumatic brake runs the single application as one service command, or the
    brake_commands; components.brakes.pneumatic.system); cells_per_vehicle: brake-pipe
    cells per vehicle of the pneumatic brake (default CELLS_PER_VEHICLE); pipe_thermal: its
    pipe's thermal law (components.brakes.pneumatic.system.PIPE_THERMAL by default);
    hand_brakes: vehicle numbers (from 1, head first) with their hand brakes applied (the
    type's hand_brake_kN), as ``VehicleSpec(hand_brake=True)``; replay: a recorded head
    history (components.data.record.Record) the head is made to follow (``replay``,
    components.vehicles.replay.HeadServo); its first speed is then ``v0`` and, for a
    position record, its first position ``s0``."""

    @built_without_collection  # nothing it builds is garbage (ltdmodel.modelling.collection)
    def __init__(self, name, vehicles, *, gear="wedge", v0=0.0, track=None, catalogue=None,
                 params=None, efforts=(), schedule=(), s0=0.0, gear_options=None,
                 start="slack", individual=(), brake_commands=None, loco_brake=False,
                 brake="calibrated", cells_per_vehicle=None, pipe_thermal=None,
                 hand_brakes=(), replay=None):
        super().__init__(name)
        if replay is not None:  # the record sets the head's start (components.vehicles.replay)
            v0 = replay.initial_speed
            s0 = float(replay.value[0]) if replay.kind == "position" else s0
        self.replay = replay
        self._check_options(gear, start, individual)
        catalogue = catalogue or cat.builtin_catalogue()
        self._vehicles(vehicles, catalogue, track, start, hand_brakes)
        self._pipe_thermal = pipe_thermal
        self._check_brake_model(brake, cells_per_vehicle, loco_brake)
        route = track.extent() if track is not None else None
        commands_b = self._checked_brake_commands(brake_commands, loco_brake, route, s0)
        val = self._declare_parameters(catalogue, params, gear_options, individual, commands_b,
                               loco_brake)
        if commands_b is not None:
            brake_params = self._brake_command_parameters(commands_b)
        else:
            brake_params = None
        commands = self._driving_schedule(efforts, schedule, route, s0)
        s_head = self.state("s_head", s0, "m", "track position of the head's front",
                            nominal=100.0)
        self.s_head_state = s_head
        self._brake_pipe(s_head, commands_b, brake_params, val, cells_per_vehicle)
        gear_kw = {k: self.P.get(k, val[k]) for k in self._gear.coupling_parameters}
        gear_kw.update(gear_options or {})
        eff0 = None
        if self._locos:
            eff0 = self.parameter("effort0", val["effort0"], "-",
                                  "initial locomotive effort", -1.0, 1.0)
        self.vehicles, self.couplings, self.brakes, self.locomotives = [], [], [], []
        self.loco_brakes, self.hand_brakes = [], []
        self._units = []  # (front gear data, rear gear data, model) of each coupling
        self._prototypes = Prototypes()  # vehicles, brakes, couplings of equal arguments
        group_cmds = None
        independent = brake_params[2] if brake_params is not None else None
        for k, t in enumerate(self.types, start=1):
            if self.pneumatic is None:
                veh = self._vehicle(k, t, v0)
                brake_flanges = self._brake(k, t, commands_b)
            else:  # brake, pipe, coupling ahead, body: the least LU fill (system.py)
                brake_flanges = self._brake(k, t, commands_b)
                self.pneumatic.add_pipe(k, t.length)
                if self._has["leaking"]:
                    self.pneumatic.add_leak(k)
                ahead = None if k == 1 else self._coupling(k - 1, catalogue, gear_kw,
                                                           connect_rear=False)
                veh = self._vehicle(k, t, v0)
                if ahead is not None:
                    self.connect(ahead.flange_a, veh.front)
            forces = [veh.body] + brake_flanges
            if k == 1 and replay is not None:
                forces.append(self.add(HeadServo("replay", replay,
                                                    acceleration=veh.acceleration)).flange)
            forces += self._hand_brake(k, t)
            if self.pneumatic is not None and self.roles.get(k - 1) in ("master", "remote"):
                self.pneumatic.add_brake_valve(
                    k, 0.0 if self.roles[k - 1] == "master" else self.P["slave_lag"])
            if t.kind == "locomotive":
                if group_cmds is None:  # the head's speed exists from here on
                    group_cmds = self._commands(name, commands, self.groups, self.types,
                                                s_head, self.vehicles[0].v)
                forces += self._locomotive(k, t, veh, eff0, group_cmds, independent)
            if not self.track.level_tangent:
                tf = self.add(TrackForce(f"trk{k}", self.track, mass=veh.mass,
                                         position=s0 - self.offsets[k - 1]))
                forces.append(tf.flange)
            if len(forces) > 1:
                self.connect(*forces)
            if k > 1 and self.pneumatic is None:
                self._coupling(k - 1, catalogue, gear_kw)
        if self.pneumatic is not None:
            self.pneumatic.add_tail_vent(self._tail_venting if self.has_tail_device
                                         else "none", self.P.get("tail_lag", 0.0))
        self.equation(der(s_head) == self.vehicles[0].v)
        self.s_head = s_head
        self.track_forces = [c for c in self._children.values() if isinstance(c, TrackForce)]
        declare_energy_outputs(self)
        declare_lateral_outputs(self)  # on a curved route only (components.train.lateral)
        self.v0, self.s0 = float(v0), float(s0)
        self.equilibrium_forces = None
        self.equilibrium = None  # components.train.equilibrium.EquilibriumStart
        self._effort0 = eff0
        if start == "equilibrium":
            self._start_in_equilibrium(val, self._effort0)

    # -- the steps of __init__, in order ---------------------------------------------------
    def _check_options(self, gear, start, individual):
        """The options that need no catalogue: the gear model, the start, ``individual``."""
        name = self.name
        self._gear = gear_registry.model_class(gear, f"Train '{name}'")
        bad = sorted(set(individual) - set(INDIVIDUAL))
        if bad:
            raise ModelError(f"Train '{name}': individual={bad[0]!r}: only "
                             f"{', '.join(INDIVIDUAL)} can be given per coupling")
        if start not in START:
            raise ModelError(f"Train '{name}': start must be one of {', '.join(START)}, "
                             f"got {start!r}")
        if start == "equilibrium" and not self._gear.equilibrium_start:
            raise ModelError(f"Train '{name}': start='equilibrium' needs a gear model with a "
                             f"friction-force state; the {gear!r} model has none (start the "
                             "train with start='slack')")

    def _check_brake_model(self, brake, cells_per_vehicle, loco_brake):
        """The brake model (BRAKE_MODELS) and its options, against the catalogue's data."""
        name = self.name
        if brake not in BRAKE_MODELS:
            raise ModelError(f"Train '{name}': brake must be one of {', '.join(BRAKE_MODELS)}, "
                             f"got {brake!r}")
        if cells_per_vehicle is not None and brake != "pneumatic":
            raise ModelError(f"Train '{name}': cells_per_vehicle is an option of "
                             "brake='pneumatic'")
        if self._pipe_thermal is not None and brake != "pneumatic":
            raise ModelError(f"Train '{name}': pipe_thermal is an option of brake='pneumatic'")
        if brake == "pneumatic" and self.brake_data.pneumatic is None:
            raise ModelError(f"Train '{name}': brake='pneumatic' needs the brake data's "
                             "[pneumatic] table (brake.toml); this catalogue's has none")
        thermal = self._pipe_thermal or PIPE_THERMAL
        n = (self.brake_data.pneumatic or {}).get("pipe_polytropic_exponent", 1.0)
        if brake == "pneumatic" and thermal != "polytropic" and n != 1.0:
            # a catalogue's exponent other than the isothermal 1 would be read by nothing
            raise ModelError(f"Train '{name}': the catalogue's pipe_polytropic_exponent {n:g} "
                             f"has no effect with pipe_thermal={thermal!r}: build the train "
                             "with pipe_thermal='polytropic' to use it, or leave it at 1")
        if brake == "pneumatic" and not self._locos:  # a rake on its own
            raise ModelError(f"Train '{name}': brake='pneumatic' needs a locomotive "
                             "(its automatic brake valve charges and commands the pipe)")
        self.brake_model = brake

    def _vehicles(self, vehicles, catalogue, track, start, hand_brakes):
        """The consist: the vehicles' catalogue types, checked, their masses, roles,
        groups, positions and numbering, the hand brakes applied, and the tail device."""
        name = self.name
        brake = catalogue.brake if catalogue.brake is not None else cat.brake_data()
        specs = [v if isinstance(v, VehicleSpec) else VehicleSpec(v) for v in vehicles]
        types = []
        for i, s in enumerate(specs):
            try:
                types.append(catalogue.vehicle_type(ALIASES.get(s.type, s.type)))
            except ValueError as err:
                raise ModelError(f"Train '{name}': vehicle {i + 1}: {err}") from None
        tail = bool(types) and types[-1].kind == "device"
        self._tail_venting = types[-1].tail_venting if tail else "none"
        if tail:
            types, specs = types[:-1], specs[:-1]
        specs = _with_hand_brakes(name, specs, hand_brakes)
        for i, t in enumerate(types):
            if t.kind == "device":
                raise ModelError(f"Train '{name}': vehicle {i + 1} is the device '{t.name}'; a "
                                 "tail device can only be the last entry")
        if not types:
            raise ModelError(f"Train '{name}': no vehicles")
        _check_shoe_types(name, types, brake)
        _check_roles_and_loads(name, specs, types)
        _check_hand_brakes(name, specs, types)
        self.hand_braked = [i for i, s in enumerate(specs) if s.hand_brake]
        self.roles, self.groups = _roles(name, types, specs)
        # roles: {index: role}; groups: group name -> 0-based vehicle indices (lead first)
        self._locos = sorted(self.roles)
        self.masses = [vehicle_mass(s, t, f"Train '{name}': vehicle {i + 1}")
                       for i, (s, t) in enumerate(zip(specs, types))]
        self.gear_model = self._gear.model
        self.brake_data = brake
        self.types = types
        self.kinds = [t.kind for t in types]
        self.has_tail_device = tail
        self.track = track or Track()
        self.start = start
        lengths = [t.length for t in types]
        self.offsets = [sum(lengths[:k]) + lengths[k] / 2 for k in range(len(types))]
        self.length = float(sum(lengths))
        n_wagon = 0
        self.wagon_number = []  # 1-based wagon number (paper's numbering) or None
        for t in types:
            if t.kind == "wagon":
                n_wagon += 1
                self.wagon_number.append(n_wagon)
            else:
                self.wagon_number.append(None)

    def _checked_brake_commands(self, brake_commands, loco_brake, route, s0):
        """The brake commands, checked (None: the single application)."""
        name = self.name
        if not brake_commands:
            if loco_brake:
                raise ModelError(f"Train '{name}': loco_brake=True needs brake_commands")
            return None
        commands = check_commands(brake_commands, f"Train '{name}'",
                                  self.brake_data.pipe_pressure, route, s0)
        first_independent = next((c for c in commands if c.kind == "independent"), None)
        if not loco_brake and first_independent is not None:
            raise command_error(first_independent, f"Train '{name}'", (
                "an 'independent' brake command needs "
                + ("the locomotives' own brake: add 'loco_brake = true' to [brake]"
                   if first_independent.origin else
                   "loco_brake=True (the locomotives' own brake)")))
        return commands

    def _declare_parameters(self, catalogue, params, gear_options, individual, commands_b,
                            loco_brake):
        """The train-wide parameters (components.train.spec.TRAIN_PARAMETERS) this train
        has, their values checked and declared once (``self.P``); returns every value."""
        typed = _per_type_values(catalogue, self.types, bool(loco_brake))
        typed_names = _per_type_names(typed)
        self._has = self._conditions(typed, commands_b, loco_brake)
        val = dict(DEFAULTS)
        val.update(_brake_values(self.brake_data))
        if self.brake_data.pneumatic is not None:
            val.update(self.brake_data.pneumatic)
        for key, by_type in typed.items():
            val.update({typed_names[key][t]: v for t, v in by_type.items()})
        given = dict(params or {})
        if given.get("pipe_leakage") == 0:  # no leak: the default, nothing to declare
            given.pop("pipe_leakage")
        self._has["leaking"] = self.brake_model == "pneumatic" and float(
            given.get("pipe_leakage", val.get("pipe_leakage", 0.0))) > 0
        self._check_given(given, typed, typed_names, gear_options, individual)
        val.update(given)
        P = {}
        for p in TRAIN_PARAMETERS:
            if p.name in individual:
                continue  # each coupling declares its own (cpl{k}.{name})
            if self._present(p) and p.name != "effort0":
                # from a catalogue type: one parameter per type (the plain name for one)
                for t, n in sorted(typed_names.get(p.name, {p.name: p.name}).items()):
                    what = p.description if n == p.name else f"{p.description}, {t}"
                    P[n] = self.parameter(n, val[n], p.unit, what, p.lower, p.upper)
        self.typed_parameters = typed_names
        self.P = P
        self._has_loco_brake = self._has["loco_brake"]
        self.brake_commands = commands_b
        # each gear type's law for its couplings (shared symbols; values for individual ones)
        keys = [p.name for p in self._gear.type_parameters]
        self._laws = ({g: {k: P.get(typed_names[k][g], val[typed_names[k][g]]) for k in keys}
                       for g in typed.get(keys[0], {})} if keys else None)
        return val

    def _conditions(self, typed, commands_b, loco_brake):
        """Which conditions of TrainParameter.when this train meets."""
        locos = self._locos
        type_models = {p.name: cls.model for cls, p in gear_registry.type_parameters()}
        return {"always": True, "remote": any(r == "remote" for r in self.roles.values()),
                "tail": self.has_tail_device, "locomotive": bool(locos),
                "single": commands_b is None,
                "commands": commands_b is not None and self.brake_model == "calibrated",
                "loco_brake": bool(loco_brake and locos),
                "pneumatic_loco_brake": bool(loco_brake and locos)
                and self.brake_model == "pneumatic",
                "calibrated": self.brake_model == "calibrated",
                "pneumatic": self.brake_model == "pneumatic",
                "charged": commands_b is not None or self.brake_model == "pneumatic",
                "polytropic_pipe": self.brake_model == "pneumatic"
                and (self._pipe_thermal or PIPE_THERMAL) == "polytropic",
                "accelerated_release": self.brake_model == "pneumatic" and any(
                    t.air_brake_modelled and t.brake is not None and t.brake.accelerated_release
                    for t in self.types),
                # a gear model's per-type parameters: the train's model, with catalogue data
                **{m: m == self._gear.model and any(typed.get(p) for p, pm in
                                                    type_models.items() if pm == m)
                   for m in set(type_models.values())}}

    def _present(self, p):
        """Whether the train has the TrainParameter ``p``."""
        if p.when == "gear":
            return p.name in self._gear.coupling_parameters
        return self._has[p.when]

    def _missing(self, p):
        """Why the train does not have the TrainParameter ``p``."""
        if p.when == "gear":
            return (f"the train's gear model {self._gear.model!r} does not take it "
                    "(components.draft_gears.registry)")
        return WHEN_MISSING[p.when]

    def _check_given(self, given, typed, typed_names, gear_options, individual):
        """params=, gear_options= and individual= name parameters this train has, each
        once."""
        name = self.name
        kinds = {n: PARAMETERS[n.rpartition(".")[2]] for names in typed_names.values()
                 for n in names.values()}  # every per-type name -> its TrainParameter
        kinds.update(PARAMETERS)
        unknown = sorted(set(given) - set(kinds))
        if unknown:
            raise ModelError(f"Train '{name}': unknown parameter {unknown[0]!r}"
                             f"{_single_type_hint(unknown[0], typed_names)}; known: "
                             + ", ".join(sorted(kinds)))
        for key in sorted(given):
            if not self._present(kinds[key]):
                raise ModelError(f"Train '{name}': parameter '{key}' has no effect: "
                                 f"{self._missing(kinds[key])}")
            if key in typed_names and key not in typed_names[key].values():
                raise ModelError(
                    f"Train '{name}': parameter '{key}' is ambiguous: the train has "
                    f"{len(typed[key])} {_type_words(key)} ({', '.join(sorted(typed[key]))}), "
                    f"each with its own '{key}'; give "
                    + " or ".join(f"'{n}'" for n in sorted(typed_names[key].values())))
        shadowed = sorted(set(gear_options or {}) & set(PARAMETERS))
        if shadowed:
            raise ModelError(f"Train '{name}': gear_options['{shadowed[0]}'] would shadow the "
                             f"train-wide parameter '{shadowed[0]}'; give it in params=")
        for key in individual:
            if not self._present(PARAMETERS[key]):
                raise ModelError(f"Train '{name}': individual '{key}' has no effect: "
                                 f"{self._missing(PARAMETERS[key])}")

    def _driving_schedule(self, efforts, schedule, route, s0):
        """The locomotives' commands, checked (numbered 1.. as their effort_t{i} /
        effort_x{i})."""
        name = self.name
        commands = [as_command(c, f"Train '{name}': efforts") for c in efforts]
        commands += [as_command(c, f"Train '{name}': schedule") for c in schedule]
        self.schedule_commands = commands
        if commands and not self._locos:
            raise ModelError(f"Train '{name}': a driving schedule has no effect: the train "
                             "has no locomotive")
        check_schedule(commands, self.groups, f"Train '{name}'", route, s0)
        return commands

    def _brake_pipe(self, s_head, commands_b, brake_params, val, cells_per_vehicle):
        """The brake pipe: the pneumatic brake's (``pneumatic``: its pipe, valves and
        reservoirs, built vehicle by vehicle), or the calibrated ``pipe`` of the single
        application or of the brake commands."""
        self.pneumatic = None
        if self.brake_model == "pneumatic":
            P = self.P
            if commands_b is None:  # the single application as one service command
                cmds, times, reductions = ([BrakeCommand(0.0, "service", 1.0)],
                                           [P["t_brake"]], [P["reduction"]])
            else:
                cmds = [c for c in commands_b if c.kind != "independent"]
                times, reductions, _ = brake_params
            self.pipe = None
            self.solver_defaults = SOLVER_DEFAULTS
            self.pneumatic = PneumaticBrakeSystem(
                self, P, val["pipe_pressure"], cmds, times, reductions, s_head,
                cells=CELLS_PER_VEHICLE if cells_per_vehicle is None else cells_per_vehicle,
                **({} if self._pipe_thermal is None else {"thermal": self._pipe_thermal}))
            return
        roles, locos = self.roles, self._locos
        devices = [("master" if roles[i] == "master" else "slave", self.offsets[i])
                   for i in locos if roles[i] != "trailing"]
        if self.has_tail_device:
            devices.append(("tail", self.length))
        if not locos:
            devices = [("master", 0.0)]
        if commands_b is None:
            self.pipe = self.add(BrakePipe("pipe", devices, **_shared(BrakePipe, self.P)))
            return
        P = self.P
        times, reductions, _ = brake_params
        lags = {"master": 0.0, "slave": P.get("slave_lag"), "tail": P.get("tail_lag")}
        self.pipe = self.add(CommandedBrakePipe(
            "pipe", [(r, x, lags[r]) for r, x in devices],
            [c for c in commands_b if c.kind != "independent"], times, reductions,
            tail_venting=self._tail_venting, head_position=s_head,
            **_shared(CommandedBrakePipe, P)))

    def _vehicle(self, k, t, v0):
        """The rigid body ``veh{k}`` of vehicle k (1-based)."""
        res = t.resistance
        args = (self.masses[k - 1], v0, (res.a, res.b, res.c), t.length)
        key = static_key(args)  # None for a shared mass symbol: then built, not bound
        veh = self.add(self._prototypes.build(
            None if key is None else ("vehicle", key), f"veh{k}",
            lambda: Vehicle(f"veh{k}", args[0], v0=v0, davis=args[2], length=args[3])))
        self.vehicles.append(veh)
        return veh

    def _brake(self, k, t, commands_b):
        """The air brake ``brk{k}`` of a braked vehicle: a ControlValve under brake
        commands, else a BrakeCylinder of the single application; its flanges."""
        if not (t.air_brake_modelled and t.brake is not None):
            return []
        x = self.offsets[k - 1]
        # the brakes of one brake type differ only in what they read of the pipe at x
        if self.pneumatic is not None:
            b = self.pneumatic.add_wagon_brake(k, t.brake)
        elif commands_b is not None:
            b = self.add(self._prototypes.build(
                ("control valve", id(t.brake)), f"brk{k}",
                lambda pipe, emergency, release: ControlValve(
                    f"brk{k}", pipe=pipe, mode_emergency=emergency, mode_release=release,
                    brake=t.brake, **_shared(ControlValve, self.P)),
                arguments=(self.pipe.pressure(x), self.pipe.emergency_mode(x),
                           self.pipe.release_mode(x))))
        else:
            b = self.add(self._prototypes.build(
                ("brake cylinder", id(t.brake)), f"brk{k}",
                lambda reduction: BrakeCylinder(
                    f"brk{k}", reduction=reduction, brake=t.brake, table=(
                        self.brake_data.cylinder_reduction, self.brake_data.cylinder_pressure),
                    **_shared(BrakeCylinder, self.P)),
                arguments=(self.pipe.local_reduction(x),)))
        self.brakes.append(b)
        return [b.flange]

    def _hand_brake(self, k, t):
        """The applied hand brake ``hbrk{k}`` of vehicle k, if it has one; its flanges."""
        if k - 1 not in self.hand_braked:
            return []
        friction = t.brake.friction if t.brake is not None else None
        hb = self.add(HandBrake(f"hbrk{k}", force=t.hand_brake, friction=friction,
                                **_shared(HandBrake, self.P)))
        self.hand_brakes.append(hb)
        return [hb.flange]

    def _locomotive(self, k, t, veh, eff0, group_cmds, independent):
        """The locomotive ``loco{k}`` of its group's commands and, with loco_brake, its own
        brake ``lbrk{k}``; their flanges."""
        P = self.P
        group = next(g for g, members in self.groups.items() if k - 1 in members)
        loco = self.add(Locomotive(
            f"loco{k}", t, mass=veh.mass, effort0=eff0, commands=group_cmds[group],
            ramp_rate=P["ramp_rate"], adhesion=P[self.typed_parameters["adhesion"][t.name]]))
        self.locomotives.append(loco)
        flanges = [loco.flange]
        if self._has_loco_brake:
            sized = {key: P[names[t.name]] for key, names in self.typed_parameters.items()
                     if key in LOCO_BRAKE_TYPED}  # the type's size (catalogue)
            position = {"head_position": self.s_head_state, "position_width": POSITION_WIDTH}
        if self._has_loco_brake and self.pneumatic is not None:
            lb = self.pneumatic.add_loco_brake(k, independent, sized, **position)
        elif self._has_loco_brake:
            kw = _shared(LocoBrake, P)
            kw.update(sized)
            lb = self.add(LocoBrake(
                f"lbrk{k}", pipe=self.pipe.pressure(self.offsets[k - 1]),
                independent=independent, **position, **kw))
        if self._has_loco_brake:
            self.loco_brakes.append(lb)
            flanges.append(lb.flange)
        return flanges

    def _coupling(self, k, catalogue, gear_kw, connect_rear=True):
        """The coupling ``cpl{k}`` between vehicles k and k + 1 (1-based), of the train's
        gear model or its fallback (components.draft_gears.registry); connect_rear=False:
        vehicle k + 1 is not built yet, the caller connects its front to ``flange_a``."""
        front = catalogue.draft_gear(self.types[k - 1].draft_gear)
        rear = catalogue.draft_gear(self.types[k].draft_gear)
        cls = gear_registry.coupling_model(self._gear, front, rear,
                                           f"Train '{self.name}': coupling {k}")
        # every unit between gears of the same types is built from the same arguments
        def make():
            kw = dict(gear_kw)
            if cls.type_parameters:
                kw["friction"] = self._laws
            return Coupling(f"cpl{k}", front, rear, model=cls.model, **kw)

        c = self.add(self._prototypes.build((front.name, rear.name, cls.model), f"cpl{k}",
                                            make, bind=coupling_like))
        self.couplings.append(c)
        self._units.append((front, rear, cls.model))
        self.connect(self.vehicles[k - 1].rear, c.flange_b)
        if connect_rear:
            self.connect(c.flange_a, self.vehicles[k].front)
        return c

    def _brake_command_parameters(self, commands):
        """Parameters of the brake commands: for the pipe, the times (``brake_t{i}``, s)
        or positions (``brake_x{i}``, m) and the service reductions
        (``brake_reduction{i}``, Pa, None for the others); for the locomotives' own brake,
        [(time, ``brake_pressure{i}`` Pa)] of the independent commands."""
        times, reductions, independent = [], [], []
        for i, c in enumerate(commands, start=1):
            if c.position is None:
                ti = self.parameter(f"brake_t{i}", c.time, "s",
                                    f"time of brake command {i} ({c.kind})")
            else:
                ti = self.parameter(f"brake_x{i}", c.position, "m",
                                    f"head position of brake command {i} ({c.kind})")
            if c.kind == "independent":
                independent.append((ti, self.parameter(
                    f"brake_pressure{i}", c.pressure, "Pa",
                    f"locomotive cylinder pressure of brake command {i}", lower=0.0),
                    c.position is not None))
                continue
            times.append(ti)
            reductions.append(None if c.reduction is None else self.parameter(
                f"brake_reduction{i}", c.reduction, "Pa",
                f"total brake-pipe reduction of brake command {i}", lower=0.0))
        return times, reductions, independent

    def _commands(self, name, commands, groups, types, s_head, v_head):
        """Per group, the Locomotive commands [(time expression, effort), ...]: the
        parameters of each command declared once, a remote group's with its radio lag."""
        declared = []  # the commands were checked by check_schedule
        for i, c in enumerate(commands, start=1):
            if c.time is not None:
                trig = self.parameter(f"effort_t{i}", c.time, "s", f"time of effort {i}")
            else:
                trig = self.parameter(f"effort_x{i}", c.position, "m",
                                      f"track position of effort {i}")
            targets = list(groups) if c.group is None else [c.group]
            if c.notch is None:
                effort = c.effort
            else:
                values = {notch_effort(c, types[groups[g][0]], g) for g in targets}
                if len(values) > 1:
                    raise command_error(c, f"Train '{name}'", (
                        f"schedule command {c.describe()}: the groups' locomotives have "
                        "different notch counts; give the command per group"))
                effort = values.pop()
            e = self.parameter(f"effort{i}", effort, "-", f"effort command {i}", -1.0, 1.0)
            ramp = None
            if c.ramp is not None:  # its length a parameter too (s or m)
                kind, length = c.ramp
                ramp = self.parameter(f"effort_ramp{i}", length, kind, f"ramp of effort {i}",
                                      positive=True)
            declared.append((c, trig, e, ramp))
        out = {}
        for g in groups:
            lag = 0.0 if g == "master" else self.P["slave_lag"]
            cmds = []
            for i, (c, trig, e, ramp) in enumerate(declared, start=1):
                if c.group is not None and c.group != g:
                    continue
                if c.time is not None:
                    t_cmd = trig + lag
                else:
                    # (time - t_i) / command_width == (s - lag v - x_i) / POSITION_WIDTH
                    pos = s_head - lag * v_head - trig
                    t_cmd = time - pos * (_COMMAND_WIDTH / POSITION_WIDTH)
                if c.ramp is None:
                    cmds.append((t_cmd, e))
                else:
                    cmds.append((t_cmd, e, self._ramp(f"ramp{i}_{g}", c, ramp, t_cmd, trig,
                                                      lag, s_head, v_head)))
            out[g] = cmds
        return out

    def _ramp(self, name, command, length, t_cmd, trig, lag, s_head, v_head):
        """The fraction (0 -> 1) of a ramped command done (``length``: the symbol of its
        ramp, s or m): over its own kind (a time after a time, a distance after a
        position) directly, else through a state ``{name}`` that counts the fraction
        since the command was given."""
        kind = command.ramp[0]
        by_time = command.time is not None

        def clamped(x):  # smooth min(max(x, 0), 1)
            return softplus(x, RAMP_WIDTH) - softplus(x - 1.0, RAMP_WIDTH)

        if by_time and kind == "s":
            return clamped((time - t_cmd) / length)
        if not by_time and kind == "m":
            return clamped((s_head - lag * v_head - trig) / length)
        given = 0.5 * (1 + ca.tanh((time - t_cmd) / _COMMAND_WIDTH))
        done = self.state(name, 0.0, "-", f"fraction of the ramp of {command.describe()}")
        rate = given * (smooth_abs(v_head, 1e-3) if kind == "m" else 1.0) / length
        self.equation(der(done) == rate)
        # the state starts at 0: scaled so that the ramp is exactly 0 there, 1 at its end
        at_start = clamped(0.0)
        return (clamped(done) - at_start) / (1.0 - at_start)

    def _start_in_equilibrium(self, val, effort0):
        """Start every coupling where the model's own equations hold it with the train
        accelerating as one body under the forces at t = 0 (components.train.equilibrium)."""
        gaps = [c._parameters["gap"].symbol if "gap" in c._parameters else self.P["gap"]
                for c in self.couplings]

        def guess(T):  # the quasi-static strokes on the unsmoothed tables
            return [static_stroke(front, rear, model, float(Tk), val)
                    for (front, rear, model), Tk in zip(self._units, T)]

        self.equilibrium = EquilibriumStart(
            self, [g / 2 for g in gaps], [c.smoothing["stroke"] for c in self.couplings],
            effort0, guess)
        s_rel, F, T = self.equilibrium.solve()
        self.equilibrium_forces = T
        for c, sk, Fk in zip(self.couplings, s_rel, F):
            c._variables["s_rel"].start = float(sk)
            c._variables["F"].start = float(Fk)

    def equilibrium_start(self, params=None):
        """The equilibrium start (states ``cpl{k}.s_rel``, ``cpl{k}.F`` and the
        locomotives' effort ``loco{k}.u``, name -> value) for the parameter values
        ``params`` (name -> value, SI, as ``simulate(params=)``; the others at their
        declared values), for ``initial=``.  Needs ``start="equilibrium"``."""
        if self.equilibrium is None:
            raise ModelError(f"Train '{self.name}': equilibrium_start() needs "
                             "start=\"equilibrium\"")
        by_name = {}  # the compiled model's parameter names (path below the train)
        for comp in self.walk():
            prefix = comp.path[len(self.path) + 1:]
            for pname, par in comp._parameters.items():
                by_name[f"{prefix}.{pname}" if prefix else pname] = par.symbol
        values = {}
        for key, value in (params or {}).items():
            if key not in by_name:
                raise ModelError(f"Train '{self.name}': equilibrium_start(): no parameter "
                                 f"{key!r}")
            values[by_name[key].element_hash()] = float(value)
        s_rel, F, _ = self.equilibrium.solve(values)
        out = {}
        for c, sk, Fk in zip(self.couplings, s_rel, F):
            out[f"{c.name}.s_rel"], out[f"{c.name}.F"] = float(sk), float(Fk)
        if self.locomotives:
            u0 = values.get(self._effort0.element_hash(),
                            declared_parameter(self._effort0).value)
            out.update({f"{lo.name}.u": u0 for lo in self.locomotives})
        return out

    # -- construction helpers --------------------------------------------------------------
    @classmethod
    def from_types(cls, types, *, name="train", **kw):
        """A train from a list of catalogue type names, head first (see the class)."""
        return cls(name, list(types), **kw)

    @classmethod
    def from_toml(cls, path, **overrides):
        """A train from a consist TOML file (components.data.consist); keyword arguments
        override the file's settings (gear, v0, params, track, start, ...); a
        ``catalogue`` is the base on which the file's ``catalogue`` folder is overlaid."""
        from ltdmodel.components.data.consist import load_consist

        base = overrides.pop("catalogue", None)  # the file's own catalogue is laid over it
        spec = load_consist(path, catalogue=base)
        kw = spec.train_kwargs()
        if base is not None:
            kw.setdefault("catalogue", base)
        params = dict(kw.pop("params", {}))
        params.update(overrides.pop("params", {}) or {})
        kw.update(overrides)
        return cls(kw.pop("name"), kw.pop("vehicles"), params=params, **kw)

    def simulate(self, t_end, *, dt=0.1, params=None, progress=None, **options):
        """Compile and integrate this train from 0 to ``t_end`` s on a ``dt`` s output grid
        with the validated tolerances (components.train.spec.TOLERANCES; ``options`` override
        them).  From an equilibrium start, ``params`` that move it (efforts, masses, gear
        data, slack) move it too: the start is recomputed for them
        (``equilibrium_start``).  Returns the Result (its ``compile_time`` attribute: the
        compile time, s)."""
        import time as _time

        import ltdmodel as ltd

        tc = _time.perf_counter()
        model = ltd.compile(self)
        compile_time = _time.perf_counter() - tc
        t = np.linspace(0.0, t_end, int(round(t_end / dt)) + 1)
        initial = None
        if self.equilibrium is not None and params:
            model.parameter_vector(params)  # the model's own checks and messages first
            initial = self.equilibrium_start(params)  # recomputed for these values
        res = ltd.simulate(model, t, params=params, initial=initial, progress=progress,
                           **{**TOLERANCES, **options})
        res.compile_time = compile_time + res.build_time
        return res

    # -- naming helpers --------------------------------------------------------------------
    @property
    def n_vehicles(self):
        return len(self.vehicles)

    def coupling_force_names(self):
        """``cpl{k}.f`` for every coupling, head first (tension positive, N)."""
        return [f"{c.name}.f" for c in self.couplings]

    def describe(self):
        n_w = sum(1 for k in self.kinds if k == "wagon")
        n_l = sum(1 for k in self.kinds if k == "locomotive")
        tail = " + tail device" if self.has_tail_device else ""
        return (f"{n_l} locomotive(s) + {n_w} wagons{tail}"
                f", {self.length:.0f} m, {sum(t.mass for t in self.types) / 1e3:.0f} t, "
                f"{self.gear_model} gears")


# -- helpers -----------------------------------------------------------------------------------

def _roles(name, types, specs):
    """Locomotive roles {index: role} and groups {name: [indices, lead first]}."""
    locos = [i for i, t in enumerate(types) if t.kind == "locomotive"]
    masters = [i for i in locos if specs[i].role == "master"]
    if len(masters) > 1:
        raise ModelError(f"Train '{name}': more than one master locomotive "
                         f"(vehicles {', '.join(str(i + 1) for i in masters)})")
    master = masters[0] if masters else (locos[0] if locos else None)
    roles = {}
    for i in locos:
        role = specs[i].role
        behind_loco = i > 0 and types[i - 1].kind == "locomotive"
        if i == master:
            role = "master"
        elif role is None:
            role = "trailing" if behind_loco else "remote"
        elif role == "trailing" and not behind_loco:
            raise ModelError(f"Train '{name}': vehicle {i + 1} ({types[i].name}) is a trailing "
                             "unit but is not coupled directly behind a locomotive")
        roles[i] = role
    groups, n_remote, group_of = {}, 0, {}
    for i in locos:
        if roles[i] == "trailing":  # in multiple with the locomotive directly ahead
            group_of[i] = group_of[i - 1]
        elif roles[i] == "master":
            group_of[i] = "master"
        else:
            n_remote += 1
            group_of[i] = f"remote{n_remote}"
        groups.setdefault(group_of[i], []).append(i)
    return roles, groups


def _type_words(key):
    """What the types of a per-type parameter are, for messages."""
    if key == "adhesion" or key in LOCO_BRAKE_TYPED:
        return "locomotive types"
    model = next(cls.model for cls, p in gear_registry.type_parameters() if p.name == key)
    return f"{model} gear types"


def _per_type_values(catalogue, types, loco_brake=False):
    """{parameter: {type name: catalogue value}} of the train-wide parameters that come
    from a catalogue type: the per-type parameters of every gear model
    (components.draft_gears.registry: the wedge law theta, h1, h2, h3 of each wedge gear
    type), the adhesion of each locomotive type and, with loco_brake, the size of its
    own brake (catalogue [TYPE.loco_brake], else the defaults: LOCO_BRAKE_TYPED)."""
    out = {}
    models = [cls for cls in gear_registry.models().values() if cls.type_parameters]
    for t in types:
        g = catalogue.draft_gear(t.draft_gear) if t.draft_gear else None
        for cls in models:
            values = cls.type_values(g) if g is not None and g.kind == cls.kind else None
            for p in cls.type_parameters if values else ():
                out.setdefault(p.name, {})[g.name] = values[p.name]
        if t.kind == "locomotive":
            out.setdefault("adhesion", {})[t.name] = t.traction.adhesion
            for key in LOCO_BRAKE_TYPED if loco_brake else ():
                size = t.loco_brake
                out.setdefault(key, {})[t.name] = (
                    DEFAULTS[key] if size is None else getattr(size, LOCO_BRAKE_TYPED[key]))
    return out


def _shared(component, P):
    """The keyword arguments of a brake component that are train-wide parameters: those
    of its ``train_parameters`` the train has (symbols of ``P``)."""
    return {q: P[q] for q in component.train_parameters if q in P}


def _brake_values(brake):
    """The train-wide parameters' values from the catalogue's brake data (SI)."""
    return {"wave_speed": brake.wave_speed,
            "apply_time_constant": brake.apply_time_constant,
            "release_time_constant": brake.release_time_constant,
            "friction_k": brake.shoe_friction_k, "friction_a": brake.shoe_friction_a,
            "friction_b": brake.shoe_friction_b,
            "pipe_pressure": brake.pipe_pressure,
            "volume_ratio": brake.cylinder_pressure[1] / brake.cylinder_reduction[1],
            "emergency_first_stage": brake.emergency_first_stage_pressure,
            "emergency_pressure": brake.emergency_pressure,
            "emergency_first_stage_time_constant": brake.emergency_first_stage_time_constant,
            "emergency_second_stage_time_constant":
                brake.emergency_second_stage_time_constant}


def _per_type_names(typed):
    """{parameter: {type name: parameter name}}: the plain name (``h1``) when the train
    has one type of it, ``{type}.{parameter}`` (``MT-2.h1``) for each of several."""
    return {key: {t: key if len(by_type) == 1 else f"{t}.{key}" for t in by_type}
            for key, by_type in typed.items()}


def _single_type_hint(given, typed_names):
    """For ``MT-2.h1`` on a train whose only wedge gear type is the MT-2: its name."""
    t, _, key = given.rpartition(".")
    if typed_names.get(key) == {t: key}:
        return f" (the train's only {_type_words(key)[:-1]} is '{t}': its parameter is '{key}')"
    return ""


def _check_roles_and_loads(name, specs, types):
    """A role only for a locomotive, a load only for a wagon."""
    for i, s in enumerate(specs):
        if s.role is not None and types[i].kind != "locomotive":
            raise ModelError(f"Train '{name}': vehicle {i + 1} ({types[i].name}) is not a "
                             f"locomotive and cannot have the role {s.role!r}")
        if s.load is not None and types[i].kind != "wagon":
            raise ModelError(f"Train '{name}': vehicle {i + 1} ({types[i].name}) is not a "
                             f"wagon and cannot have a load ({s.load!r}); give its mass")


def _with_hand_brakes(name, specs, hand_brakes):
    """The specs with the hand brakes of ``hand_brakes`` (vehicle numbers from 1) applied."""
    specs = list(specs)
    for n in hand_brakes:
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= len(specs):
            raise ModelError(f"Train '{name}': hand_brakes: {n!r} is not a vehicle number "
                             f"(1 to {len(specs)})")
        specs[n - 1] = replace(specs[n - 1], hand_brake=True)
    return specs


def _check_hand_brakes(name, specs, types):
    """A hand brake applied only on a vehicle whose type has one (hand_brake_kN)."""
    for i, (s, t) in enumerate(zip(specs, types)):
        if s.hand_brake and t.hand_brake is None:
            raise ModelError(f"Train '{name}': vehicle {i + 1} ({t.name}) has its hand brake "
                             "applied, but its catalogue type has no hand brake "
                             "(hand_brake_kN)")


def _check_shoe_types(name, types, brake):
    """The rational shoe friction (friction_k, friction_a, friction_b) is one law per
    train, the brake data's: a braked vehicle of that law whose shoes are of another type
    would silently get it (a type with its own friction table has its own law)."""
    for i, t in enumerate(types):
        if t.air_brake_modelled and t.brake is not None and t.brake.friction.is_default \
                and t.brake.shoe_type != brake.shoe_type:
            raise ModelError(
                f"Train '{name}': vehicle {i + 1} ({t.name}) has brake shoes of type "
                f"{t.brake.shoe_type!r}, but the train's shoe friction (friction_k, "
                f"friction_a, friction_b, from brake.toml [shoe]) is that of "
                f"{brake.shoe_type!r}: one shoe law per train; give the vehicle type "
                f"shoe_type = {brake.shoe_type!r} or the catalogue a brake.toml whose "
                "[shoe] describes its shoes")
