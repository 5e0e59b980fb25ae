"""Consist files: a train as plain TOML (read with tomllib; nothing in it is executed).

Layout (``studies/consists/shuohuang_1p1.toml`` is the paper's 1+1 train)::

    name = "shuohuang_1p1"            # a Python identifier (the model's name)
    description = "the paper's 1+1 train"  # optional, free text
    gear = "wedge"                    # optional: a gear model of the registry
                                      # (components.draft_gears.registry): "wedge"
                                      # (default), "lookup", "elastic"
    initial_speed_kmh = 79.6          # optional, default 0

    [brake]                           # optional; every key optional
    command_time_s = 0.0
    reduction_kPa = 170.0
    wave_speed_m_per_s = 250.0
    slave_lag_s = 3.5
    tail_lag_s = 3.5
    reduction_rate_kPa_per_s = 20.0
    quick_service_kPa = 40.0
    quick_service_time_s = 1.0
    rate_length_m = 1e9
    rate_exponent = 1.0
    apply_time_constant_s = 8.0
    release_time_constant_s = 10.0
    brake_scale = 1.0
    model = "pneumatic"               # the brake model: "pneumatic" (components.brakes.
                                      # pneumatic; the calibrated keys above are then
                                      # errors: they have no effect) or "calibrated"; without
                                      # it "pneumatic", unless the file gives keys of the
                                      # calibrated law or its train has no locomotive or no
                                      # [pneumatic] brake data (_brake_model)
    loco_brake = true                 # with brake commands: the locomotives' own brake
                                      # (components.brakes.loco_brake, sized by the loco_*
                                      # defaults of components.train.spec), which "independent"
                                      # commands need

    [[brake.commands]]                # optional: a brake-command schedule instead of
    time_s = 10.0                     # command_time_s / reduction_kPa
                                      # (components.train.brake_commands)
    kind = "service"                  # "service", "release", "emergency", "independent"
    reduction_kPa = 50.0              # service only: the total reduction
                                      # (position_m = 3000.0 instead of time_s: by the head's
                                      # position; pressure_kPa = 300.0: independent only)

    [couplings]                       # optional
    gap_mm = 10.0
    stick_damping_kN_s_per_m = 3000.0
    individual = ["h1"]               # optional: each coupling its own h1 (cpl{k}.h1), for
                                      # sweeps that vary it per coupling

    [[vehicles]]                      # head first, one table per group
    type = "HXD1"                     # a catalogue vehicle type
    role = "master"                   # locomotives only, optional
    count = 1                         # optional, default 1

    [[vehicles]]
    type = "C80"
    count = 105

    [tail]                            # optional: a controllable train-tail device
    type = "train-tail-device"

Optional keys for a user's own train (all new keys are optional; files of the older
format read as before):

    catalogue = "my_catalogue"        # a folder (relative to this file) with any of
                                      # vehicles.toml, draft_gears.toml, brake.toml,
                                      # overlaid on the built-in catalogue
    route = "route.toml"              # a route file (relative), or an inline [route] table:
                                      #   [route.gradient] distance_m = [...], per_mille = [...]
                                      #   [route.curves] distance_m = [...], radius_m = [...]
                                      #   (optional cant_mm = [...], transition_m = [...],
                                      #   resistance = "600/R" or "per-degree":
                                      #   components.vehicles.track)
    initial_position_m = 0.0          # track position of the head's front at t = 0
    start = "equilibrium"             # or "slack" (default: couplers mid-slack)
    schedule = "schedule.toml"        # a file of [[schedule]] tables (a top-level key,
                                      # before any table), or [[schedule]] tables inline:

    [driving]                         # optional
    initial_effort = 0.3              # locomotive effort at t = 0 (+traction, -dyn. brake)
    ramp_rate_per_s = 0.1             # effort change per second at most

    [[schedule]]                      # components.train.schedule: one command per table
    time_s = 10.0                     # or position_m = 1200.0
    effort = 0.6                      # or notch = 6 (locomotives with notches)
    ramp_s = 20.0                     # optional: ramp to it over 20 s (or ramp_m = 300.0:
                                      # over 300 m of the head's travel); default a step
    group = "remote1"                 # optional: "master", "remote1", ...; default all
                                      # or brake = "service" (a brake command: the
                                      # [[brake.commands]] keys, 'brake' for 'kind')

    [[vehicles]]
    type = "C80"
    count = 40
    load = "empty"                    # wagons: "loaded" (default), "empty" or a fraction
                                      # of the payload (0.5); or mass_t = 60.0
    hand_brake = true                 # optional: every vehicle of the entry with its hand
                                      # brake applied (the type's hand_brake_kN)

    hand_brakes = [1, 2]              # a top-level key (before any table): these
                                      # vehicles (numbers from 1, head first, the tail
                                      # device not counted) with their hand brakes applied

Roles: "master", "trailing" (in multiple with the locomotive ahead, no lag), "remote"
(radio, ``slave_lag_s`` late; "slave" is the older name).

Units are in the key names.  The file is read with components.data.toml_reader against
the schemas below (CONSIST, VEHICLE, SCHEDULE; the route's is components.vehicles.track.ROUTE,
a brake command's components.train.brake_commands.toml_schema); load_consist then checks
what lies between keys and files, one step each (the catalogue overlay, the schedule, the
brake commands, the vehicles against the catalogue, the route).  Errors name the file and
the line: an unknown key, a key with the right quantity but another unit
(``slave_lag_ms``), a missing field, a value of the wrong type, an unknown vehicle type;
and, when the train is built, every schedule and brake command (times, positions against
the route, order, efforts, notches, reductions: components.train.schedule,
components.train.brake_commands) at the line of its table (docs/user-guide.md, "The checks
a consist file goes through").
"""

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

from ltdmodel.components.data import catalogue as cat
from ltdmodel.components.data import toml_reader as toml
from ltdmodel.components.draft_gears import registry as gear_registry
from ltdmodel.components.train.brake_commands import toml_command, toml_schema
from ltdmodel.components.train.schedule import Command
from ltdmodel.components.train.spec import (
    ALIASES,
    BRAKE_MODELS,
    CALIBRATED_LAW,
    LOADS,
    PARAMETERS,
    ROLE_ALIASES,
    ROLES,
    VehicleSpec,
    consist_keys,
)
from ltdmodel.components.train.train import INDIVIDUAL
from ltdmodel.components.vehicles.track import Track

from ltdmodel.errors import InputFileError

#: [brake], [couplings] and [driving] keys: name -> (train parameter, factor to SI), from
#: components.train.spec.TRAIN_PARAMETERS (the factors are those of the keys' units,
#: components.data.toml_reader.UNITS: tests/components/test_toml_reader.py)
BRAKE_KEYS = consist_keys("brake")
COUPLING_KEYS = consist_keys("couplings")
DRIVING_KEYS = consist_keys("driving")


def _parameters(keys, **more):
    """A table of train parameters (finite numbers, in SI) and ``more`` fields."""
    return toml.Schema({**{key: toml.number() for key in keys}, **more})


def _name_fault(name):
    """What is wrong with a ``name`` string (None: a Python identifier, the model's name)."""
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
        return f"must be an identifier string, not {name!r}"
    return None


def _individual_fault(names):
    """What is wrong with ``individual`` (None: a list of coupling parameters that each
    coupling gets of its own, Train ``individual=``)."""
    if not (isinstance(names, list) and all(n in INDIVIDUAL for n in names)):
        return (f"must be a list of names from {', '.join(INDIVIDUAL)} (each coupling its "
                f"own), not {names!r}")
    return None


def _gear_fault(gear):
    """What is wrong with a ``gear`` value (None: a gear model of the registry,
    components.draft_gears.registry)."""
    models = gear_registry.models()
    if gear not in models:
        return "must be one of " + ", ".join(f'"{m}"' for m in models) + f", not {gear!r}"
    return None


#: what a consist file holds (components.data.toml_reader); the relations between keys
#: (a role for locomotives only, brake commands in one place, ...) are load_consist's steps
VEHICLE = toml.Schema({
    "type": toml.anything(True),  # checked against the catalogue
    "role": toml.text(choices=(*ROLES, *ROLE_ALIASES),
                      expect=f"must be one of {', '.join(ROLES)} (or 'slave')"),
    "count": toml.integer(default=1, low=1, expect="must be a whole number >= 1"),
    "load": toml.anything(),  # "loaded", "empty" or a fraction: checked with the type
    "mass_t": toml.number(positive=True),
    "hand_brake": toml.boolean(default=False),
}, entry="[[vehicles]] entry")
CONSIST = toml.Schema({
    "name": toml.text(True, expect="must be an identifier string", check=_name_fault),
    "vehicles": toml.tables(VEHICLE, True),
    "gear": toml.anything(default="wedge", check=_gear_fault),
    "initial_speed_kmh": toml.number(default=0.0),
    "initial_position_m": toml.number(default=0.0),
    "start": toml.text(choices=("slack", "equilibrium"), expect='must be "slack" or '
                                                               '"equilibrium"'),
    "catalogue": toml.text(expect="must be a folder name (string)"),
    "route": toml.anything(),  # a file name or a [route] table
    "schedule": toml.anything(),  # [[schedule]] tables or a file name
    "brake": toml.table(_parameters(BRAKE_KEYS, commands=toml.tables(toml_schema()),
                                    loco_brake=toml.boolean(default=False),
                                    model=toml.text(choices=BRAKE_MODELS, expect=(
                                        "must be one of "
                                        + ", ".join(repr(m) for m in BRAKE_MODELS))))),
    "couplings": toml.table(_parameters(COUPLING_KEYS, individual=toml.anything(
        default=(), check=_individual_fault))),
    "driving": toml.table(_parameters(DRIVING_KEYS)),
    "tail": toml.table(toml.Schema({"type": toml.anything(True)})),
    "hand_brakes": toml.anything(),  # vehicle numbers: _hand_brakes
}, free=("description",))
#: a locomotive command of a [[schedule]] (a brake command: components.train.brake_commands)
SCHEDULE = toml.Schema({key: toml.anything() for key in ("time_s", "position_m", "effort",
                                                          "notch", "group", "ramp_s",
                                                          "ramp_m")})
TOP_KEYS = CONSIST.keys
VEHICLE_KEYS = VEHICLE.keys
SCHEDULE_KEYS = SCHEDULE.keys


@dataclass
class ConsistSpec:
    """A parsed consist: name, vehicles (VehicleSpec, head first; a tail device last),
    gear, v0 (m/s), params (train parameters, SI), catalogue (the built-in one with the
    file's overlaid), track (components.vehicles.track.Track or None), schedule (Commands), s0
    (m), start ("slack" or "equilibrium", None: the Train's default)."""

    name: str
    vehicles: list
    gear: str = "wedge"
    v0: float = 0.0
    params: dict = field(default_factory=dict)
    description: str = ""
    catalogue: object = None
    track: object = None
    schedule: list = field(default_factory=list)
    s0: float = 0.0
    start: str | None = None
    brake_commands: list = field(default_factory=list)
    individual: tuple = ()
    loco_brake: bool = False
    brake_model: str | None = None

    def train_kwargs(self):
        kw = {"name": self.name, "vehicles": list(self.vehicles), "gear": self.gear,
              "v0": self.v0, "params": dict(self.params)}
        if self.catalogue is not None:
            kw["catalogue"] = self.catalogue
        if self.track is not None:
            kw["track"] = self.track
        if self.schedule:
            kw["schedule"] = list(self.schedule)
        if self.s0:
            kw["s0"] = self.s0
        if self.start is not None:
            kw["start"] = self.start
        if self.brake_commands:
            kw["brake_commands"] = list(self.brake_commands)
        if self.loco_brake:
            kw["loco_brake"] = True
        if self.individual:
            kw["individual"] = tuple(self.individual)
        if self.brake_model is not None:
            kw["brake"] = self.brake_model
        return kw


def load_consist(path, catalogue=None):
    """Read a consist TOML file into a :class:`ConsistSpec`; an InputFileError (a
    ModelError) naming the file and line on any problem.  catalogue: the catalogue to
    build on (default the built-in one); a ``catalogue = "DIR"`` key of the file is
    overlaid on it."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "no such consist file")
    doc = toml.read(path, "consist file")
    top = doc.top()
    data = top.read(CONSIST)
    catalogue = _catalogue(data, catalogue or cat.builtin_catalogue(), path.parent)
    schedule, commands = _schedule(data, path.parent)
    commands, loco_brake = _brake_commands(data, commands)
    params = _train_parameters(data)
    return ConsistSpec(
        name=data["name"], vehicles=_vehicles(data, catalogue), gear=data["gear"],
        v0=data["initial_speed_kmh"], params=params,
        description=str(data.get("description", "")),
        catalogue=catalogue if data["catalogue"] is not None else None,
        track=_route(data, path.parent), schedule=schedule, s0=data["initial_position_m"],
        start=data["start"], brake_commands=commands, loco_brake=loco_brake,
        individual=tuple((data["couplings"] or {}).get("individual") or ()),
        brake_model=_brake_model(data, params, catalogue))


def _brake_model(data, params, catalogue):
    """The file's brake model: its ``[brake] model``, else the default of a consist file
    (docs/user-guide.md, "Which brake a consist file gets"): "pneumatic", unless the file's
    train parameters ``params`` hold keys of the calibrated pipe law (only that law has
    them: ``when`` "calibrated" or "commands" in components.train.spec), or its train cannot
    have the pneumatic brake (no locomotive to charge and command the pipe, or a catalogue
    without ``[pneumatic]`` brake data): then "calibrated", the keys' law, as before the
    default changed."""
    table = data["brake"] or {}
    if table.get("model") is not None:
        return table["model"]
    if any(PARAMETERS[name].when in CALIBRATED_LAW for name in params):
        return "calibrated"
    brake = catalogue.brake
    if brake is None or brake.pneumatic is None:
        return "calibrated"
    types = (catalogue.vehicle_type(ALIASES.get(e["type"], e["type"])) for e in data["vehicles"])
    if not any(t.kind == "locomotive" for t in types):
        return "calibrated"
    return "pneumatic"


def _catalogue(data, catalogue, here):
    """The catalogue with the file's ``catalogue = "DIR"`` overlaid (if any)."""
    folder = data["catalogue"]
    if folder is None:
        return catalogue
    try:
        return catalogue.overlay(cat.load_catalogue(here / folder, overlay=False))
    except ValueError as err:
        raise data.table.error("catalogue", f"catalogue {folder!r}: {err}") from None


def _train_parameters(data):
    """{train parameter: value (SI)} from [brake], [couplings] and [driving]."""
    params = {}
    for section, keys in (("brake", BRAKE_KEYS), ("couplings", COUPLING_KEYS),
                          ("driving", DRIVING_KEYS)):
        table = data[section] or {}
        for key, (name, _factor) in keys.items():
            if table.get(key) is not None:
                params[name] = table[key]
    return params


def _brake_commands(data, in_schedule):
    """The brake commands (from [[brake.commands]], or those of the [[schedule]]) and
    loco_brake, with the rules between them and the [brake] keys."""
    brake = data["brake"]
    if brake is None:
        return in_schedule, False
    where = brake.table
    if in_schedule:
        for key in ("commands", "command_time_s", "reduction_kPa"):
            if key in brake.written:
                raise where.error(key, f"'{key}' in [brake] cannot be combined with brake "
                                       "commands in the [[schedule]]: give the brake commands "
                                       "in one place")
    commands = in_schedule
    if brake["commands"] is not None:
        commands = [replace(toml_command(c), origin=(where.doc.file, c.table.line(),
                                                     f"[[brake.commands]] {i + 1}"))
                    for i, c in enumerate(brake["commands"])]
        for key in ("command_time_s", "reduction_kPa"):
            if key in brake.written:
                raise where.error(key, f"'{key}' cannot be combined with [[brake.commands]] "
                                       "(the commands give the times and reductions)")
    if brake["loco_brake"] and not commands:
        raise where.error("loco_brake", "'loco_brake = true' needs brake commands "
                                        "([[brake.commands]] tables or [[schedule]] entries "
                                        "with a 'brake' field)")
    return commands, brake["loco_brake"]


def _vehicles(data, catalogue):
    """The VehicleSpecs of the [[vehicles]] tables (head first) and the [tail]."""
    known = sorted(set(catalogue.vehicles) | set(ALIASES))
    specs = []
    for entry in data["vehicles"]:
        vt = _vehicle_type(entry, catalogue, known)
        if vt.kind == "device":
            raise entry.table.error("type", f"'{entry['type']}' is a device, not a vehicle: put "
                                            "it in a [tail] table")
        _check_role(entry, vt)
        _check_load(entry, vt)
        if entry["hand_brake"] and vt.hand_brake is None:
            entry.fail("hand_brake", f"needs a hand brake in the catalogue entry of "
                                     f"'{entry['type']}' (hand_brake_kN)")
        spec = VehicleSpec(entry["type"], entry["role"], entry["load"], entry["mass_t"],
                           entry["hand_brake"])
        specs.extend([spec] * entry["count"])
    specs = _hand_brakes(data, specs, catalogue)
    tail = data["tail"]
    if tail is not None:
        ttype = tail["type"]
        if not isinstance(ttype, str) or ttype not in known or catalogue.vehicle_type(
                ALIASES.get(ttype, ttype)).kind != "device":
            raise tail.table.error("type", f"[tail] type {ttype!r} is not a device type")
        specs.append(VehicleSpec(ttype))
    return specs


def _hand_brakes(data, specs, catalogue):
    """The specs with the hand brakes of ``hand_brakes = [n, ...]`` (vehicle numbers from
    1, head first) applied; each a vehicle whose type has a hand brake."""
    numbers = data["hand_brakes"]
    if numbers is None:
        return specs
    top = data.table
    if not isinstance(numbers, list):
        top.fail("hand_brakes", f"must be a list of vehicle numbers, not {numbers!r}")
    specs = list(specs)
    for n in numbers:
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= len(specs):
            top.fail("hand_brakes", f"has {n!r}, which is not a vehicle number (1 to "
                                    f"{len(specs)}, head first)")
        vtype = specs[n - 1].type
        if catalogue.vehicle_type(ALIASES.get(vtype, vtype)).hand_brake is None:
            top.fail("hand_brakes", f"has vehicle {n} ({vtype}), whose catalogue type has no "
                                    "hand brake (hand_brake_kN)")
        specs[n - 1] = replace(specs[n - 1], hand_brake=True)
    return specs


def _vehicle_type(entry, catalogue, known):
    vtype = entry["type"]
    if not isinstance(vtype, str) or vtype not in known:
        raise entry.table.error("type", f"unknown vehicle type {vtype!r} (known: "
                                        f"{', '.join(known)})")
    return catalogue.vehicle_type(ALIASES.get(vtype, vtype))


def _check_role(entry, vt):
    if entry["role"] is None:
        return
    if vt.kind != "locomotive":
        entry.fail("role", f"applies to locomotives only, not to '{entry['type']}'")
    if entry["count"] != 1 and entry["role"] != "trailing":
        raise entry.table.error("count", "a locomotive with a 'role' must have count 1")


def _check_load(entry, vt):
    load, vtype = entry["load"], entry["type"]
    if load is not None:
        if vt.kind != "wagon":
            entry.fail("load", f"applies to wagons only, not to '{vtype}'")
        ok = load in LOADS if isinstance(load, str) else (
            toml.is_number(load) and 0 <= load <= 1)
        if not ok:
            entry.fail("load", f"must be \"loaded\", \"empty\" or a fraction of the payload in "
                               f"[0, 1], not {load!r}")
        if isinstance(load, str) and load != "loaded" and (vt.tare is None
                                                           or vt.payload is None):
            entry.fail("load", f"needs tare_t and payload_t in the catalogue entry of "
                               f"'{vtype}'")
    if entry["mass_t"] is not None and load is not None:
        raise entry.table.error("mass_t", "give 'load' or 'mass_t', not both")


def load_route(path):
    """A Track from a route file: ``[gradient] distance_m = [...], per_mille = [...]``
    (positive uphill in the direction of travel) and optional ``[curves] distance_m =
    [...], radius_m = [...]`` (0 = tangent); an InputFileError naming the file otherwise
    (components.vehicles.track.Track.from_toml)."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "no such route file")
    return Track.from_toml(path)


def _route(data, here):
    """The Track of ``route``: a route file (relative to the consist) or a [route] table."""
    route = data["route"]
    if route is None:
        return None
    top = data.table
    if isinstance(route, str):
        try:
            return load_route(here / route)
        except ValueError as err:
            raise top.error("route", f"route {route!r}: {err}") from None
    if isinstance(route, dict):
        return Track.from_table(top.sub("route"), "route")
    raise top.error("route", "'route' must be a file name or a [route] table")


def _schedule(data, here):
    """The locomotive commands and the brake commands of the [[schedule]] (tables of the
    consist, or of a file named by ``schedule``)."""
    entries = data["schedule"]
    if entries is None:
        return [], []
    top = data.table
    file = top.doc.file
    if isinstance(entries, str):
        entries, label = _schedule_file(top, here / entries, entries), Path(entries).name
        lines = [top.line("schedule")] * len(entries)  # the file's lines are not the consist's
    elif isinstance(entries, list) and all(isinstance(e, dict) for e in entries):
        label, lines = file, [top.doc.line(("schedule", n)) for n in range(len(entries))]
    else:
        raise top.error("schedule", "'schedule' must be [[schedule]] tables or a file name")
    out, brake = [], []
    for n, (e, line) in enumerate(zip(entries, lines)):
        where = f"{label}: [[schedule]] {n + 1}"
        origin = (file, line, where)
        if "brake" in e:  # a brake command: the [[brake.commands]] keys, 'brake' for 'kind'
            t = toml.Table(top.doc, (), e, line=line, prefix=f"{where}: ",
                           label="a brake command", entry="the brake command")
            brake.append(replace(toml_command(t.read(toml_schema("brake")), "brake"),
                                 origin=origin))
            continue
        t = toml.Table(top.doc, (), e, line=line, prefix=f"{label}: ",
                       label=f"[[schedule]] {n + 1}")
        c = t.read(SCHEDULE)
        try:
            out.append(Command(time=c["time_s"], position=c["position_m"], effort=c["effort"],
                               notch=c["notch"], group=c["group"], origin=origin,
                               ramp_s=c["ramp_s"], ramp_m=c["ramp_m"]))
        except ValueError as err:
            raise InputFileError(file, f"{where}: {err}", line) from None
    return out, brake


def _schedule_file(top, path, name):
    """The [[schedule]] tables of a schedule file (errors at the consist's ``schedule``)."""
    if not path.is_file():
        raise top.error("schedule", f"schedule file {name!r} not found")
    try:
        sub = toml.read(path, "schedule file").data
    except InputFileError as err:
        raise top.error("schedule", f"schedule {name!r}: {err}") from None
    entries = sub.get("schedule")
    if set(sub) - {"schedule", "description"} or not isinstance(entries, list) or not all(
            isinstance(e, dict) for e in entries):
        raise top.error("schedule", f"schedule {name!r}: expected [[schedule]] tables only")
    return entries
