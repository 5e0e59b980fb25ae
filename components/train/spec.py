"""What a train is made of, as data: consist entries, role names, train-wide parameters.

This module sits below both ``components.train.train`` (which builds the model) and
``components.data.consist`` (which reads consist files), so that neither imports the other.

* :class:`VehicleSpec`: one entry of a consist (type, locomotive role, load);
* :data:`ALIASES`: short type names;
* :data:`TRAIN_PARAMETERS`: every train-wide parameter ONCE, with its default, unit,
  description, bounds, the condition under which a train has it, and its consist-file
  key and factor to SI.  The Train's defaults and declarations, the consist keys and the
  table in docs/parameters.md (:func:`parameters_markdown`, checked by a test) all follow
  from it;
* :data:`TOLERANCES` and :data:`STICK_DAMPING`: the safe defaults (the integration
  tolerances and the coupling damping of the validated studies), in one place.
"""

from dataclasses import dataclass

from ltdmodel.components.brakes.pneumatic.data import CONSIST_KEYS as PNEUMATIC_CONSIST_KEYS
from ltdmodel.components.brakes.pneumatic.data import FIELDS as PNEUMATIC_FIELDS
from ltdmodel.components.draft_gears import registry as gear_registry

from ltdmodel.errors import ModelError

#: short names accepted for catalogue types
ALIASES = {"TAIL": "train-tail-device"}

#: locomotive roles: the master (the driver's cab), trailing units in multiple with the
#: unit ahead (trainlined: same command, no lag, no brake-pipe venting of their own) and
#: remote units (distributed power, commanded by radio ``slave_lag`` late and venting the
#: brake pipe where they stand).  "slave" is the older name of "remote".
ROLES = ("master", "trailing", "remote")
ROLE_ALIASES = {"slave": "remote"}

#: the brake models: the calibrated pipe law (components.brakes.brake_pipe, command_pipe,
#: the validated default of the paper's studies) or the pneumatic brake
#: (components.brakes.pneumatic: pipe, valves and reservoirs as states of the DAE)
BRAKE_MODELS = ("calibrated", "pneumatic")
#: the train parameters' conditions (TrainParameter.when) that only the calibrated pipe law
#: has: a consist file giving one of them keeps that law (components.data.consist)
CALIBRATED_LAW = ("calibrated", "commands")

#: loads of a wagon: the catalogue's mass (loaded), tare only, or a fraction of the payload
LOADS = ("loaded", "empty")

#: integration tolerances the validated train studies use (docs/validation.md): reltol and
#: abstol on the scaled states (0.01 mm/s, 0.01 mm of stroke, 10 N of gear force, 1 Pa).
#: 1e-4 / 1e-5 agrees with 1e-5 / 1e-6 within 1 kN on the paper's full-service stop; the
#: simulate() default (1e-6 / 1e-8) is for small models and is 3-6x slower on a train.
TOLERANCES = {"reltol": 1e-4, "abstol": 1e-5}

#: N s/m: the calibrated micro-slip damping of stuck gears (docs/validation.md), the value
#: of studies/consists/shuohuang_1p1.toml; without it a stuck gear rings undamped and the
#: solver crawls (benchmarks/bench_damping.py)
STICK_DAMPING = 3e6


@dataclass(frozen=True)
class VehicleSpec:
    """One entry of a consist.

    type: a catalogue type name (or an alias such as "TAIL");
    role: locomotives only, one of :data:`ROLES` (default: the first locomotive is the
    master, a locomotive coupled directly behind a master/trailing/remote locomotive is
    a trailing unit of it, any other one is a remote);
    load: wagons only: None or "loaded" (the catalogue mass), "empty" (the tare) or a
    number in [0, 1] (tare + that fraction of the payload);
    mass: kg, overrides the catalogue mass (and load) of this vehicle;
    hand_brake: its hand brake applied for the run (the type's catalogue hand_brake_kN)."""

    type: str
    role: str | None = None
    load: str | float | None = None
    mass: float | None = None
    hand_brake: bool = False

    def __post_init__(self):
        if self.role is not None and self.role in ROLE_ALIASES:
            object.__setattr__(self, "role", ROLE_ALIASES[self.role])
        if self.role is not None and self.role not in ROLES:
            raise ModelError(f"vehicle '{self.type}': role must be one of {', '.join(ROLES)} "
                             f"(or 'slave' for remote), not {self.role!r}")
        if self.load is not None:
            ok = self.load in LOADS if isinstance(self.load, str) else (
                not isinstance(self.load, bool) and isinstance(self.load, (int, float))
                and 0.0 <= self.load <= 1.0)
            if not ok:
                raise ModelError(f"vehicle '{self.type}': load must be 'loaded', 'empty' or a "
                                 f"fraction of the payload in [0, 1], not {self.load!r}")
        if not isinstance(self.hand_brake, bool):
            raise ModelError(f"vehicle '{self.type}': hand_brake must be True or False, "
                             f"not {self.hand_brake!r}")
        if self.mass is not None and not self.mass > 0:
            raise ModelError(f"vehicle '{self.type}': mass must be positive (kg), "
                             f"not {self.mass!r}")


def vehicle_mass(spec, vtype, where):
    """Mass (kg) of a consist entry of catalogue type ``vtype``: its ``mass``, else its
    ``load`` from the type's tare and payload, else the catalogue mass."""
    if spec.mass is not None:
        return float(spec.mass)
    if spec.load is None or spec.load == "loaded":
        return vtype.mass
    if vtype.tare is None or vtype.payload is None:
        raise ModelError(f"{where}: load {spec.load!r} needs tare_t and payload_t in the "
                         f"catalogue entry of '{vtype.name}'")
    fraction = 0.0 if spec.load == "empty" else float(spec.load)
    return vtype.tare + fraction * vtype.payload


@dataclass(frozen=True)
class TrainParameter:
    """One train-wide parameter.

    default: SI value, or None when it comes from the catalogue (``source`` says from
    where); when: the trains that have it ("always", "remote": a remote locomotive,
    "tail": a tail device, "gear": a gear model that takes it, a model's name ("wedge"):
    that model's per-type parameters with catalogue data, "locomotive"); section,
    key, factor: its consist-file table, key and factor to SI (None: not in the file)."""

    name: str
    default: float | None
    unit: str
    description: str
    lower: float | None = None
    upper: float | None = None
    when: str = "always"
    section: str | None = None
    key: str | None = None
    factor: float = 1.0
    source: str = ""


_P = TrainParameter
#: the pneumatic fields present only on some pneumatic trains (components.train.train):
#: the accelerated release's with a vehicle type whose valve has it, the leakage when above 0
PNEUMATIC_WHEN = {"pipe_polytropic_exponent": "polytropic_pipe",
                  "accelerated_release_choke": "accelerated_release",
                  "accelerated_release_limit": "accelerated_release",
                  "pipe_leakage": "leaking"}
#: every train-wide parameter, in the order the Train declares them; sources and
#: calibration of the defaults: docs/parameters.md, docs/validation.md
TRAIN_PARAMETERS = (
    _P("t_brake", 0.0, "s", "brake command time", when="single", section="brake",
       key="command_time_s"),
    _P("reduction", 0.0, "Pa", "brake-pipe reduction (170 kPa full service)", lower=0.0,
       when="single", section="brake", key="reduction_kPa", factor=1e3),
    _P("wave_speed", None, "m/s", "brake-wave speed", lower=1e-3, section="brake",
       key="wave_speed_m_per_s", source="brake.toml wave_speed_m_per_s", when="calibrated"),
    _P("slave_lag", 3.5, "s", "radio lag of remote locomotives (Table 2: 3.5 s)", lower=0.0,
       when="remote", section="brake", key="slave_lag_s", source="paper Table 2"),
    _P("tail_lag", 3.5, "s", "lag of the controllable tail device", lower=0.0, when="tail",
       section="brake", key="tail_lag_s",
       source="ASSUMPTION: commanded by radio like a remote"),
    _P("reduction_rate", 20e3, "Pa/s", "local brake-pipe reduction rate", lower=1.0,
       section="brake", key="reduction_rate_kPa_per_s", factor=1e3,
       source="calibrated (docs/validation.md)", when="calibrated"),
    _P("quick_service", 40e3, "Pa", "local quick-service reduction of the valves", lower=0.0,
       section="brake", key="quick_service_kPa", factor=1e3, source="ASSUMPTION",
       when="calibrated"),
    _P("quick_service_time", 1.0, "s", "duration of the local quick service", lower=1e-3,
       section="brake", key="quick_service_time_s", source="ASSUMPTION", when="calibrated"),
    _P("rate_length", 1e9, "m", "distance over which the local reduction rate halves",
       lower=1e-3, section="brake", key="rate_length_m",
       source="calibrated (docs/validation.md)", when="calibrated"),
    _P("rate_exponent", 1.0, "-", "exponent of the distance law of the local rate",
       lower=0.0, section="brake", key="rate_exponent", when="calibrated"),
    _P("reduction_width", 0.01, "-", "smoothing of the end of the reduction (relative)",
       lower=0.0, when="calibrated"),
    _P("arrival_width", 0.05, "s", "smoothing of the earliest-wave minimum", lower=1e-6,
       when="calibrated"),
    _P("ramp_width", 0.1, "s", "smoothing of the local reduction ramp", lower=1e-6,
       when="calibrated"),
    _P("apply_time_constant", None, "s", "brake-cylinder fill time constant", lower=1e-3,
       section="brake", key="apply_time_constant_s",
       source="brake.toml apply_time_constant_s", when="calibrated"),
    _P("release_time_constant", None, "s", "brake-cylinder exhaust time constant",
       lower=1e-3, section="brake", key="release_time_constant_s",
       source="brake.toml release_time_constant_s", when="calibrated"),
    _P("friction_k", None, "-", "shoe friction k of k (v+a)/(b v+a)", lower=0.0,
       source="brake.toml [shoe]"),
    _P("friction_a", None, "km/h", "shoe friction a of k (v+a)/(b v+a)", lower=1e-3,
       source="brake.toml [shoe]"),
    _P("friction_b", None, "-", "shoe friction b of k (v+a)/(b v+a)", lower=0.0,
       source="brake.toml [shoe]"),
    _P("brake_scale", 1.0, "-", "scale of every shoe force (calibration)", lower=0.0,
       section="brake", key="brake_scale"),
    _P("brake_speed_width", 1e-3, "m/s", "speed below which brake forces fade", lower=1e-9,
       section="brake", key="brake_speed_width_m_per_s",
       source="shoe friction at rest (docs/architecture.md, Standstill)"),
    # the couplings': present when the train's gear model takes them (its
    # coupling_parameters, components.draft_gears.registry)
    _P("gap", 0.010, "m", "coupler slack per coupling (Table 2: 10 mm)", lower=0.0,
       when="gear", section="couplings", key="gap_mm", factor=1e-3, source="paper Table 2"),
    _P("stick_damping", STICK_DAMPING, "N*s/m", "damping of stuck gears (micro-slip)",
       lower=0.0, when="gear", section="couplings", key="stick_damping_kN_s_per_m", factor=1e3,
       source="calibrated (docs/validation.md)"),
    _P("stick_velocity", 0.01, "m/s", "saturation velocity of the stick damping", lower=1e-9,
       when="gear", section="couplings", key="stick_velocity_mm_per_s", factor=1e-3,
       source="docs/architecture.md, Speed"),
    _P("stroke_width", 5e-4, "m", "gear smoothing of corners", lower=1e-9, when="gear"),
    _P("force_width", 2e3, "N", "gear smoothing of the bounds", lower=1e-9, when="gear"),
    _P("velocity_width", 1e-3, "m/s", "gear smoothing of the stroke rate", lower=1e-12,
       when="gear"),
    # the parameters of each gear type (the wedge law): the gear models' own
    # (components.draft_gears.registry), present when the train has that model
    *(_P(p.name, None, p.unit, p.description, p.lower, p.upper, when=cls.model,
         source=p.source) for cls, p in gear_registry.type_parameters()),
    _P("ramp_rate", 0.1, "1/s", "locomotive effort ramp rate", lower=1e-6, when="locomotive",
       section="driving", key="ramp_rate_per_s",
       source="ASSUMPTION: 10 s from idle to full effort"),
    _P("adhesion", None, "-", "adhesion coefficient (Table 2: 0.35)", lower=0.0,
       when="locomotive", source="vehicles.toml traction.adhesion of the master"),
    _P("effort0", 0.0, "-", "initial locomotive effort (+traction, -dynamic brake)",
       lower=-1.0, upper=1.0, when="locomotive", section="driving", key="initial_effort"),
    # the brake-command model (components.brakes.command_pipe, control_valve, loco_brake)
    _P("pipe_pressure", None, "Pa", "charged brake-pipe pressure (600 kPa)", lower=1.0,
       when="charged", source="brake.toml pressure_kPa"),
    _P("emergency_wave_speed", 280.0, "m/s", "emergency brake-wave speed", lower=1e-3,
       when="commands", section="brake", key="emergency_wave_speed_m_per_s",
       source="ASSUMPTION: faster than the service wave (docs/parameters.md)"),
    _P("release_rate", 10e3, "Pa/s", "brake-pipe refill rate next to a feed valve",
       lower=1.0, when="commands", section="brake", key="release_rate_kPa_per_s",
       factor=1e3, source="ASSUMPTION"),
    _P("emergency_rate", 300e3, "Pa/s", "local emergency venting rate", lower=1.0,
       when="commands", source="ASSUMPTION: 600 kPa in 2 s"),
    _P("recharge_time_constant", 30.0, "s", "auxiliary-reservoir recharge time constant",
       lower=1e-3, when="commands", section="brake", key="recharge_time_constant_s",
       source="ASSUMPTION: the valve's charging choke"),
    _P("volume_ratio", None, "-", "auxiliary reservoir / brake cylinder volume ratio",
       lower=1e-3, when="commands", source="slope of the brake.toml valve table (2.5)"),
    _P("release_band", 10e3, "Pa", "release sensitivity of the 120 valve", lower=0.0,
       when="commands", source="ASSUMPTION"),
    _P("emergency_first_stage", None, "Pa", "first-stage emergency cylinder pressure",
       lower=0.0, when="charged", source="brake.toml emergency_first_stage_kPa"),
    _P("emergency_pressure", None, "Pa", "final emergency cylinder pressure", lower=0.0,
       when="commands", source="brake.toml emergency_pressure_kPa"),
    _P("emergency_first_stage_time_constant", None, "s", "first-stage emergency fill",
       lower=1e-3, when="commands",
       source="brake.toml emergency_first_stage_time_constant_s"),
    _P("emergency_second_stage_time_constant", None, "s", "second-stage emergency fill",
       lower=1e-3, when="commands",
       source="brake.toml emergency_second_stage_time_constant_s"),
    _P("emergency_stage_width", 5e3, "Pa", "smoothing of the emergency stage switch",
       lower=1e-6, when="commands"),
    _P("loco_bail_off", 1.0, "-", "bail-off of the locomotives' automatic brake (1: bailed "
       "off)", lower=0.0, upper=1.0, when="loco_brake",
       source="vehicles.toml: the HXD1's brake is kept bailed off"),
    _P("loco_auto_max", 420e3, "Pa", "locomotive automatic-brake cylinder maximum", lower=0.0,
       when="loco_brake", source="ASSUMPTION"),
    _P("loco_brake_gain", 1.31, "m^2", "locomotive shoe force per cylinder Pa", lower=0.0,
       when="loco_brake", source="ASSUMPTION: 550 kN at 420 kPa"),
    # the locomotives' own brake with the pneumatic brake (components.brakes.pneumatic.
    # loco_brake_valve: its relay valve fed from the main reservoir)
    _P("loco_auto_ratio", 2.5, "-", "locomotive cylinder pressure per Pa of pipe reduction",
       lower=0.0, when="pneumatic_loco_brake",
       source="the wagons' 2.5 ratio (brake.toml [cylinder]); ASSUMPTION for the HXD1"),
    _P("loco_cylinder_volume", 10e-3, "m^3", "locomotive brake cylinders' volume (all)",
       lower=0.0, when="pneumatic_loco_brake",
       source="ASSUMPTION: 8 disc-brake cylinders of about 1.2 l"),
    _P("loco_relay_port", 4e-3, "m", "locomotive brake relay valve port diameter", lower=0.0,
       when="pneumatic_loco_brake",
       source="ASSUMPTION: the cylinders filled to 420 kPa in about 3 s"),
    # the pneumatic brake (components.brakes.pneumatic; brake.toml [pneumatic])
    *(_P(name, None, unit, description, lower=0.0, when=PNEUMATIC_WHEN.get(name, "pneumatic"),
         source=f"brake.toml [pneumatic] {key}",
         **({"section": "brake", "key": key, "factor": factor}
            if name in PNEUMATIC_CONSIST_KEYS else {}))
      for name, key, factor, unit, description in PNEUMATIC_FIELDS),
)
del _P

PARAMETERS = {p.name: p for p in TRAIN_PARAMETERS}

#: where a condition of :attr:`TrainParameter.when` is missing, the sentence of the error
WHEN_MISSING = {
    "remote": "the train has no remote locomotive",
    "tail": "the train has no tail device",
    "gear": "the train's gear model does not take it (components.draft_gears.registry)",
    # a gear model's per-type parameters: its own sentence
    **{cls.model: cls.when_missing for cls in gear_registry.models().values()
       if cls.type_parameters},
    "locomotive": "the train has no locomotive",
    "single": "the train has brake_commands, which give the times and reductions",
    "commands": "the train has no brake_commands (the single application of t_brake and "
                "reduction)",
    "loco_brake": "the train has no locomotive brake (loco_brake=True with locomotives)",
    "pneumatic_loco_brake": "the train has no locomotive brake with the pneumatic brake "
                            "(loco_brake=True and brake='pneumatic')",
    "calibrated": "the train's brake is pneumatic (brake='pneumatic'), which has no such law",
    "pneumatic": "the train's brake is the calibrated one (brake='calibrated'); this is a "
                 "parameter of brake='pneumatic'",
    "charged": "the train has neither brake_commands nor the pneumatic brake",
    "polytropic_pipe": "the train's brake pipe is not polytropic (brake='pneumatic' with "
                       "pipe_thermal='polytropic'; the default pipe_thermal is "
                       "'heat-transfer', which has no exponent)",
    "accelerated_release": "no vehicle of the train has a valve with accelerated release "
                           "(the catalogue's [TYPE.brake] accelerated_release) and the "
                           "pneumatic brake",
    "leaking": "the train's brake pipe does not leak (brake='pneumatic' with pipe_leakage "
               "above 0 when the train is built: brake.toml [pneumatic] or the consist's "
               "[brake] pipe_leakage_kPa_per_min)",
}


def consist_keys(section):
    """{consist key: (parameter name, factor to SI)} of a consist-file table."""
    return {p.key: (p.name, p.factor) for p in TRAIN_PARAMETERS if p.section == section}


def parameters_markdown():
    """The table of train-wide parameters for docs/parameters.md."""
    rows = ["| Parameter | Default | Unit | Consist key | Present when | Meaning | Source |",
            "|---|---|---|---|---|---|---|"]
    for p in TRAIN_PARAMETERS:
        default = "catalogue" if p.default is None else f"{p.default:g}"
        key = f"`[{p.section}] {p.key}`" if p.key else "-"
        rows.append(f"| `{p.name}` | {default} | {p.unit} | {key} | {p.when} | "
                    f"{p.description} | {p.source or '-'} |")
    return "\n".join(rows)
