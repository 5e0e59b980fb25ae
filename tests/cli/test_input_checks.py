"""Issue 25, items 1-3: every CLI number checked at parse time (option named, exit status
2, nothing built); every schedule and brake command checked when the train is built
(file and line, or the command); every documented consist key works from the file."""

import sys

import pytest
from ltdmodel.components.data.consist import load_consist

from ltdmodel.cli.ltd import main
from tests.components.test_driving import NOTCHED

CONSIST = """
name = "small"

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 2
"""


@pytest.fixture
def nothing_built(monkeypatch, tmp_path):
    """A consist file; compiling a model, running a consist or a study fails the test."""
    import ltdmodel.components.train.run as run

    def refuse(*args, **kw):
        raise AssertionError("a model was built or compiled after a bad command line")

    monkeypatch.setattr(sys.modules["ltdmodel.compiler"], "flatten", refuse)
    monkeypatch.setattr(run, "run_consist", refuse)
    monkeypatch.setattr(run, "consist_train", refuse)
    path = tmp_path / "small.toml"
    path.write_text(CONSIST)
    return str(path)


# ---- 1. the command line ---------------------------------------------------------------------

SIMULATE = [
    (["--t-end", "0"], "argument --t-end: must be > 0, got 0"),
    (["--t-end", "-5"], "argument --t-end: must be > 0, got -5"),
    (["--t-end", "nan"], "argument --t-end: must be a finite number, got 'nan'"),
    (["--t-end", "inf"], "argument --t-end: must be a finite number, got 'inf'"),
    (["--t-end", "ten"], "argument --t-end: must be a number, got 'ten'"),
    (["--dt", "0"], "argument --dt: must be > 0, got 0"),
    (["--dt", "-0.1"], "argument --dt: must be > 0, got -0.1"),
    (["--dt", "nan"], "argument --dt: must be a finite number, got 'nan'"),
    (["--t-end", "1", "--dt", "2"], "argument --dt: must be <= --t-end (1 s), got 2"),
    (["--t-end", "100", "--dt", "1e-9"], "argument --dt: --t-end 100 s / --dt 1e-09 s gives "
     "1e+11 output times, more than 10,000,000: choose a larger --dt"),
]


@pytest.mark.parametrize("options, message", SIMULATE)
def test_simulate_numbers_are_checked_before_anything_is_built(nothing_built, capsys,
                                                                options, message):
    assert main(["simulate", nothing_built, *options, "--no-plots"]) == 2
    assert f"ltd simulate: error: {message}\n" in capsys.readouterr().err


SWEEP = [
    (["--t-end", "0"], "argument --t-end: must be > 0, got 0"),
    (["--dt", "inf"], "argument --dt: must be a finite number, got 'inf'"),
    (["--t-end", "5", "--dt", "10"], "argument --dt: must be <= --t-end (5 s), got 10"),
    (["--samples", "0"], "argument --samples: must be >= 1, got 0"),
    (["--samples", "2.5"], "argument --samples: must be a whole number, got '2.5'"),
    (["--seed", "-1"], "argument --seed: must be >= 0, got -1"),
    (["--workers", "0"], "argument --workers: must be >= 1, got 0"),
    (["--workers", "2", "--inline"], "argument --workers: not with --inline or --scheduler"),
    (["--inline", "--scheduler", "tcp://host:1"], "argument --scheduler: not with --inline"),
    (["--grid", "h1=0.2:0.4"], "argument --grid: h1='0.2:0.4' must be START:STOP:N, e.g. "
     "h1=0.2:0.4:5"),
    (["--grid", "h1=0.2:0.4:0"], "argument --grid: h1='0.2:0.4:0': N must be at least 1 and "
     "the ends finite"),
    (["--grid", "h1=nan:0.4:3"], "argument --grid: h1='nan:0.4:3': N must be at least 1 and "
     "the ends finite"),
    (["--grid", "0.2:0.4:3"], "argument --grid: must be NAME=SPEC, got '0.2:0.4:3'"),
    (["--samples", "2", "--dist", "h1=normal:0.3:-1"], "argument --dist: h1='normal:0.3:-1' "
     "must be normal:MEAN:STD or uniform:LOW:HIGH"),
    (["--dist", "h1=uniform:0.3:0.4"], "argument --dist: needs --samples N"),
]


@pytest.mark.parametrize("options, message", SWEEP)
def test_sweep_numbers_are_checked_before_anything_is_built(nothing_built, capsys, options,
                                                             message):
    assert main(["sweep", nothing_built, *options]) == 2
    assert f"ltd sweep: error: {message}\n" in capsys.readouterr().err


def test_sweep_checks_a_studys_own_options_before_anything_is_built(nothing_built, capsys):
    assert main(["sweep", "full-braking", "--inline", "--", "--wagons", "1"]) == 2
    assert ("ltd run full-braking: error: argument --wagons: must be >= 2, got 1\n"
            in capsys.readouterr().err)
    assert main(["sweep", nothing_built, "--inline", "--", "--wagons", "3"]) == 2
    assert ("ltd sweep: error: options after -- are for studies; a consist takes --route, "
            "--catalogue, --t-end and --dt\n" in capsys.readouterr().err)


RUN = [
    ("full-braking", ["--speed-kmh", "0"], "argument --speed-kmh: must be > 0, got 0"),
    ("full-braking", ["--locomotives", "0"], "argument --locomotives: must be >= 1, got 0"),
    ("full-braking", ["--locomotives", "3"], "argument --locomotives: needs --wagons"),
    ("full-braking", ["--locomotives", "3", "--wagons", "2"], "argument --wagons: must be >= "
     "--locomotives (3, one wagon behind each), got 2"),
    ("emergency-braking", ["--speed-kmh", "inf"],
     "argument --speed-kmh: must be a finite number, got 'inf'"),
    ("emergency-braking", ["--wagons", "1"], "argument --wagons: must be >= 2, got 1"),
    ("descent-cycle-braking", ["--speed-kmh", "-1"], "argument --speed-kmh: must be >= 0, "
     "got -1"),
    ("descent-cycle-braking", ["--grade", "nan"], "argument --grade: must be a finite number, "
     "got 'nan'"),
    ("descent-cycle-braking", ["--descent-m", "0"], "argument --descent-m: must be > 0, got 0"),
    ("descent-cycle-braking", ["--reduction-kPa", "0"], "argument --reduction-kPa: must be > 0, "
     "got 0"),
    ("descent-cycle-braking", ["--reduction-kPa", "700"], "argument --reduction-kPa: must be "
     "<= 600, got 700"),
    ("descent-cycle-braking", ["--apply-s", "0"], "argument --apply-s: must be > 0, got 0"),
    ("descent-cycle-braking", ["--release-s", "-3"], "argument --release-s: must be > 0, "
     "got -3"),
    ("descent-cycle-braking", ["--cycles", "0"], "argument --cycles: must be >= 1, got 0"),
    ("brake-timing", ["--margin", "-0.1"], "argument --margin: must be >= 0, got -0.1"),
    ("brake-timing", ["--max-iter", "0"], "argument --max-iter: must be >= 1, got 0"),
    ("bench-test", ["--amplitude", "0"], "argument --amplitude: must be > 0, got 0"),
    ("bench-test", ["--frequency", "nan"], "argument --frequency: must be a finite number, "
     "got 'nan'"),
    ("shunting-impact", ["--speed", "-4"], "argument --speed: must be > 0, got -4"),
    ("identify-gear", ["--mass-t", "0"], "argument --mass-t: must be > 0, got 0"),
    ("two-mass", ["--stiffness-kN-per-mm", "inf"],
     "argument --stiffness-kN-per-mm: must be a finite number, got 'inf'"),
    ("sensitivity", ["--wagons", "1"], "argument --wagons: must be >= 2, got 1"),
]


@pytest.mark.parametrize("study, options, message", RUN)
def test_study_numbers_are_checked_before_anything_is_built(nothing_built, monkeypatch,
                                                             capsys, study, options, message):
    from ltdmodel.cli.registry import studies

    loaded = studies()[study].load()
    monkeypatch.setattr(loaded, "run", lambda args: pytest.fail("the study ran"))
    assert main(["run", study, *options, "--json", "--no-plots"]) == 2
    assert f"ltd run {study}: error: {message}\n" in capsys.readouterr().err


def test_every_number_option_of_every_command_has_a_checked_type():
    """No option of ltd simulate, ltd sweep, ltd sensitivity or any study reads a bare
    float or int."""
    import argparse

    from ltdmodel.cli.ltd import _simulate_arguments
    from ltdmodel.cli.registry import studies
    from ltdmodel.cli.sensitivity import add_sensitivity_parser
    from ltdmodel.cli.sweep import add_sweep_parser

    parsers = {"simulate": argparse.ArgumentParser()}
    parsers["sensitivity"] = add_sensitivity_parser(argparse.ArgumentParser().add_subparsers())
    _simulate_arguments(parsers["simulate"])
    parsers["sweep"] = add_sweep_parser(argparse.ArgumentParser().add_subparsers())
    for name, ep in studies().items():
        parsers[name] = argparse.ArgumentParser()
        ep.load().add_arguments(parsers[name])
    bare = [(name, a.dest) for name, p in parsers.items() for a in p._actions
            if a.type in (float, int)]
    assert bare == []


# ---- 2. schedule and brake commands, from a consist file and from Python -----------------------

#: 16 lines, then a blank line 17: the tables of each case start at line 18
CHECKED = """name = "checked"
initial_position_m = 100.0

[route.gradient]
distance_m = [0.0, 2000.0]
per_mille = [0.0, 0.0]

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 2

[[vehicles]]
type = "HXD1"
"""


def toml_tables(header, entries):
    """``[[header]]`` tables, each followed by a blank line."""
    out = []
    for e in entries:
        out.append(f"[[{header}]]")
        out += [f"{k} = {v!r}".replace("'", '"') if isinstance(v, str) else f"{k} = {v}"
                for k, v in e.items()]
        out.append("")
    return "\n".join(out)


def checked_train(tmp_path, header, entries):
    from ltdmodel.components.train.train import Train

    path = tmp_path / "checked.toml"
    path.write_text(CHECKED + "\n" + toml_tables(header, entries))
    return Train.from_toml(path)


def python_train(schedule=(), brake_commands=None, **kw):
    from ltdmodel.components.train.train import Train
    from ltdmodel.components.vehicles.track import Track

    return Train.from_types(["HXD1", "C80", "C80", "HXD1"], track=Track([0.0, 2000.0],
                                                                        [0.0, 0.0]),
                            s0=100.0, schedule=schedule, brake_commands=brake_commands, **kw)


def command(entry):
    from ltdmodel.components.train.schedule import Command

    keys = {"time_s": "time", "position_m": "position"}
    return Command(**{keys.get(k, k): v for k, v in entry.items()})


def brake_command(entry):
    from ltdmodel.components.train.brake_commands import BrakeCommand

    return BrakeCommand(entry.get("time_s"), entry["kind"],
                        None if "reduction_kPa" not in entry else entry["reduction_kPa"] * 1e3,
                        None if "pressure_kPa" not in entry else entry["pressure_kPa"] * 1e3,
                        entry.get("position_m"))


NAN, INF = float("nan"), float("inf")

#: (entries, line of the last (bad) table, message, raised by the Command itself (True) or
#: by the notch lookup (None): then the Python message has no train name)
SCHEDULE_CASES = [
    ([{"time_s": 5.0, "effort": 0.5}, {"time_s": 2.0, "effort": -0.5}], 22,
     "schedule command 'effort -0.5 at t = 2 s': listed after 'effort 0.5 at t = 5 s'; the "
     "commands of group 'master' act in the order listed, so its timed commands must be in "
     "non-decreasing time order", False),
    ([{"time_s": 5.0, "effort": 0.5, "group": "remote1"}, {"time_s": 2.0, "effort": 0.2}], 23,
     "schedule command 'effort 0.2 at t = 2 s': listed after 'effort 0.5 at t = 5 s' for group "
     "'remote1'; the commands of group 'remote1' act in the order listed, so its timed "
     "commands must be in non-decreasing time order", False),
    ([{"position_m": 900.0, "effort": 0.5}, {"position_m": 300.0, "effort": 0.0}], 22,
     "schedule command 'effort 0 at 300 m': listed after 'effort 0.5 at 900 m'; the commands "
     "of group 'master' act in the order listed, so its positioned commands must be in "
     "non-decreasing position order", False),
    ([{"time_s": -1.0, "effort": 0.5}], 18,
     "schedule command 'effort 0.5 at t = -1 s': time must be >= 0 s", True),
    ([{"time_s": NAN, "effort": 0.5}], 18,
     "schedule command 'effort 0.5 at t = nan s': time must be a finite number (s), not nan",
     True),
    ([{"position_m": INF, "effort": 0.5}], 18,
     "schedule command 'effort 0.5 at inf m': position must be a finite number (m), not inf",
     True),
    ([{"time_s": 1.0, "effort": NAN}], 18,
     "schedule command 'effort nan at t = 1 s': effort must be a finite number, not nan", True),
    ([{"time_s": 1.0, "effort": 1.5}], 18,
     "schedule command 'effort 1.5 at t = 1 s': effort must lie in [-1, 1] (+1 full traction, "
     "-1 full dynamic brake), not 1.5", True),
    ([{"position_m": 2500.0, "effort": 0.5}], 18,
     "schedule command 'effort 0.5 at 2500 m': position 2500 m is outside the route (0 to "
     "2000 m)", False),
    ([{"position_m": 50.0, "effort": 0.5}], 18,
     "schedule command 'effort 0.5 at 50 m': position 50 m is behind the head's start "
     "position 100 m (it would act before the run starts)", False),
    ([{"time_s": 1.0, "notch": 3}], 18,
     "schedule command 'notch 3 at t = 1 s': locomotive type 'HXD1' of group 'master' has no "
     "notches (give effort, or notches in its catalogue entry)", None),
    ([{"time_s": 1.0, "effort": 0.5, "group": "remote2"}], 18,
     "schedule command 'effort 0.5 at t = 1 s' for group 'remote2': no locomotive group "
     "'remote2' (groups: master, remote1)", False),
]


@pytest.mark.parametrize("entries, line, message, own", SCHEDULE_CASES)
def test_schedule_commands_are_checked_from_a_file_and_from_python(tmp_path, entries, line,
                                                                    message, own):
    from ltdmodel.errors import InputFileError, ModelError

    n = len(entries)  # the last entry is the bad one
    with pytest.raises(InputFileError) as err:
        checked_train(tmp_path, "schedule", entries)
    assert str(err.value) == f"checked.toml, line {line}: checked.toml: [[schedule]] {n}: {message}"
    assert (err.value.file, err.value.line) == ("checked.toml", line)
    with pytest.raises(ModelError) as err:
        python_train([command(e) for e in entries])
    # own: raised by Command() itself; None: by the notch lookup (no train name either)
    assert str(err.value) == (message if own in (True, None) else f"Train 'train': {message}")


BRAKE_CASES = [
    ([{"time_s": 1.0, "kind": "release"}], 18,
     "brake command 1 ('release' at 1.0 s): the brake is already released"),
    ([{"time_s": 10.0, "kind": "service", "reduction_kPa": 50.0},
      {"time_s": 5.0, "kind": "release"}], 23,
     "brake command 2 ('release' at 5.0 s): automatic commands must be in increasing time "
     "order (the previous one is at 10.0 s)"),
    ([{"time_s": 1.0, "kind": "service", "reduction_kPa": 700.0}], 18,
     "brake command 1 ('service' at 1.0 s): reduction 700000 Pa must lie in (0, 600000] Pa "
     "(the charged pipe pressure)"),
    ([{"time_s": 1.0, "kind": "service", "reduction_kPa": NAN}], 18,
     "brake command 1 ('service' at 1.0 s): reduction nan Pa must lie in (0, 600000] Pa "
     "(the charged pipe pressure)"),
    ([{"time_s": -2.0, "kind": "emergency"}], 18,
     "brake command 1 ('emergency' at -2.0 s): time must be finite and >= 0 s, not -2.0"),
    ([{"time_s": INF, "kind": "emergency"}], 18,
     "brake command 1 ('emergency' at inf s): time must be finite and >= 0 s, not inf"),
    ([{"position_m": 3000.0, "kind": "emergency"}], 18,
     "brake command 1 ('emergency' at 3000.0 m): position 3000 m is outside the route (0 to "
     "2000 m)"),
    ([{"position_m": 20.0, "kind": "emergency"}], 18,
     "brake command 1 ('emergency' at 20.0 m): position 20 m is behind the head's start "
     "position 100 m (it would act before the run starts)"),
    ([{"position_m": 900.0, "kind": "emergency"}, {"position_m": 300.0, "kind": "release"}], 22,
     "brake command 2 ('release' at 300.0 m): positioned commands must be in increasing "
     "position order (the previous one is at 900.0 m)"),
    ([{"time_s": 1.0, "kind": "emergency"}, {"time_s": 2.0, "kind": "service",
                                              "reduction_kPa": 50.0}], 22,
     "brake command 2 ('service' at 2.0 s): the brake is in emergency; release it first"),
]


@pytest.mark.parametrize("entries, line, message", BRAKE_CASES)
def test_brake_commands_are_checked_from_a_file_and_from_python(tmp_path, entries, line,
                                                                 message):
    from ltdmodel.errors import InputFileError, ModelError

    n = len(entries)  # the last entry is the bad one
    with pytest.raises(InputFileError) as err:
        checked_train(tmp_path, "brake.commands", entries)
    assert str(err.value) == f"checked.toml, line {line}: [[brake.commands]] {n}: {message}"
    with pytest.raises(ModelError) as err:
        python_train(brake_commands=[brake_command(e) for e in entries])
    assert str(err.value) == f"Train 'train': {message}"


def test_a_brake_command_in_the_schedule_is_checked_at_its_line(tmp_path):
    from ltdmodel.errors import InputFileError

    with pytest.raises(InputFileError) as err:
        checked_train(tmp_path, "schedule", [{"time_s": 1.0, "effort": 0.5},
                                             {"time_s": 2.0, "brake": "release"}])
    assert str(err.value) == ("checked.toml, line 22: checked.toml: [[schedule]] 2: brake "
                              "command 1 ('release' at 2.0 s): the brake is already released")


def test_commands_in_order_are_accepted():
    """Equal times, other groups' commands between, the independent valve apart from the
    automatic one: all in order."""
    from ltdmodel.components.train.brake_commands import BrakeCommand as B

    tr = python_train([command({"time_s": 5.0, "effort": 0.5, "group": "remote1"}),
                       command({"time_s": 2.0, "effort": 0.2, "group": "master"}),
                       command({"time_s": 5.0, "effort": 0.4}),
                       command({"position_m": 100.0, "effort": 0.3}),
                       command({"position_m": 2000.0, "effort": 0.0})],
                      [B(1.0, "service", 50e3), B(1.0, "independent", pressure=200e3),
                       B(None, "release", position=1500.0), B(3.0, "independent", pressure=0.0)],
                      loco_brake=True)
    assert len(tr.loco_brakes) == 2 and len(tr.brake_commands) == 4


def test_an_independent_command_in_a_file_says_what_to_add(tmp_path):
    from ltdmodel.errors import InputFileError

    with pytest.raises(InputFileError) as err:
        checked_train(tmp_path, "brake.commands", [
            {"time_s": 1.0, "kind": "independent", "pressure_kPa": 300.0}])
    assert str(err.value) == ("checked.toml, line 18: [[brake.commands]] 1: an 'independent' "
                              "brake command needs the locomotives' own brake: add "
                              "'loco_brake = true' to [brake]")


# ---- 3. every documented consist key works from the file -------------------------------------

#: a notched diesel's catalogue entry (test data), shared with the driving tests, with a
#: hand brake
NOTCHED_CATALOGUE = NOTCHED.replace("air_brake_modelled = false\n",
                                    "air_brake_modelled = false\nhand_brake_kN = 50.0\n")


ROUTE_FILE = """
[gradient]
distance_m = [0.0, 500.0, 520.0, 3000.0]
per_mille = [0.0, 0.0, 4.0, 4.0]
"""

#: the single application, a catalogue folder, a route file, every vehicle key
SINGLE = """
name = "single"
description = "every key of the single application"
gear = "lookup"
initial_speed_kmh = 36.0
catalogue = "cat"
route = "route.toml"
initial_position_m = 200.0
start = "equilibrium"
hand_brakes = [1]

[brake]
command_time_s = 4.0
reduction_kPa = 60.0
wave_speed_m_per_s = 240.0
slave_lag_s = 3.0
tail_lag_s = 2.5
reduction_rate_kPa_per_s = 25.0
quick_service_kPa = 35.0
quick_service_time_s = 1.5
rate_length_m = 2e9
rate_exponent = 1.1
apply_time_constant_s = 7.0
release_time_constant_s = 11.0
brake_scale = 0.9
brake_speed_width_m_per_s = 0.06

[couplings]
gap_mm = 12.0
stick_damping_kN_s_per_m = 2500.0
stick_velocity_mm_per_s = 2.0
individual = ["gap"]

[driving]
initial_effort = 0.3
ramp_rate_per_s = 0.2

[[vehicles]]
type = "DL8"
role = "master"
hand_brake = true

[[vehicles]]
type = "HXD1"
role = "trailing"

[[vehicles]]
type = "C80"
count = 2
load = "empty"

[[vehicles]]
type = "C80"
load = 0.5

[[vehicles]]
type = "C80"
mass_t = 75.0

[[vehicles]]
type = "HXD1"
role = "remote"

[tail]
type = "TAIL"

[[schedule]]
time_s = 2.0
notch = 6
group = "master"
ramp_s = 3.0

[[schedule]]
position_m = 600.0
effort = -0.4
group = "remote1"
ramp_m = 50.0
"""

#: brake commands of every kind, the locomotives' own brake, an inline route
COMMANDS = """
name = "commands"
initial_speed_kmh = 50.0
initial_position_m = 100.0

[route.gradient]
distance_m = [0.0, 3000.0]
per_mille = [0.0, 0.0]

[route.curves]
distance_m = [0.0, 1000.0, 1100.0]
radius_m = [0.0, 0.0, 800.0]
cant_mm = [0.0, 0.0, 60.0]
transition_m = [0.0, 20.0, 50.0]
resistance = "per-degree"

[brake]
loco_brake = true
emergency_wave_speed_m_per_s = 280.0
release_rate_kPa_per_s = 6.0
recharge_time_constant_s = 25.0

[[brake.commands]]
time_s = 1.0
kind = "service"
reduction_kPa = 50.0

[[brake.commands]]
time_s = 2.0
kind = "independent"
pressure_kPa = 250.0

[[brake.commands]]
position_m = 400.0
kind = "release"

[[brake.commands]]
time_s = 30.0
kind = "emergency"

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 3
"""

#: a schedule file with brake entries
FROM_FILE = """
name = "from_file"
schedule = "schedule.toml"

[brake]
loco_brake = true

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
"""

SCHEDULE_FILE = """
description = "a driving schedule with brake commands"

[[schedule]]
time_s = 1.0
effort = 0.5

[[schedule]]
time_s = 3.0
brake = "service"
reduction_kPa = 70.0

[[schedule]]
time_s = 4.0
brake = "independent"
pressure_kPa = 150.0

[[schedule]]
position_m = 50.0
brake = "release"
"""


#: the brake model key
PNEUMATIC = """
name = "pneumatic"

[brake]
model = "pneumatic"
reduction_kPa = 50.0

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
"""


def test_the_brake_model_key_takes_effect_and_a_bad_one_is_an_error_at_its_line(tmp_path):
    from ltdmodel.components.train.train import Train

    from ltdmodel.errors import InputFileError

    path = tmp_path / "pneumatic.toml"
    path.write_text(PNEUMATIC)
    tr = Train.from_toml(path)
    assert tr.brake_model == "pneumatic" and tr.pneumatic is not None
    assert value(tr, "reduction") == 50e3 and [b.name for b in tr.brakes] == ["brk2"]
    path.write_text(PNEUMATIC.replace('model = "pneumatic"', 'model = "air"'))
    with pytest.raises(InputFileError, match=r"^pneumatic.toml, line 5: 'model' must be one of "
                                             r"'calibrated', 'pneumatic', not 'air'$"):
        Train.from_toml(path)


def documented_keys():
    """Every key and table name in the consist format's documentation: the
    layout in components/data/consist.py's docstring (code and comments) and the consist files
    of docs/user-guide.md."""
    import re
    import tomllib
    from pathlib import Path

    import ltdmodel.components.data.consist as consist

    doc = consist.__doc__.split("Roles:")[0]
    # a key at the start of a line, or in a comment after '#', '(', ',', ';', ']' (+ "or")
    keys = set(re.findall(r"(?:^\s*|[#(,;\]]\s*(?:or\s+)?)([A-Za-z_]\w*) = ", doc, re.M))
    for table in re.findall(r"^\s*\[\[?([\w.]+)\]\]?", doc, re.M):  # [a.b]: a and b
        keys |= set(table.split("."))
    guide = Path(__file__).resolve().parents[2] / "docs" / "user-guide.md"
    for block in re.findall(r"```toml\n(.*?)```", guide.read_text(), re.S):
        data = tomllib.loads(block)
        if isinstance(data.get("vehicles"), list):  # a consist ([[vehicles]]), not a catalogue
            keys |= all_keys(data)
    return keys


def all_keys(data):
    keys = set()
    for k, v in data.items():
        keys.add(k)
        for item in (v if isinstance(v, list) else [v]):
            if isinstance(item, dict):
                keys |= all_keys(item)
    return keys


def test_every_documented_key_is_in_the_files_below_and_every_key_is_documented():
    import tomllib

    from ltdmodel.components.data import consist
    from ltdmodel.components.train.brake_commands import TOML_KEYS

    used = set()
    for text in (SINGLE, COMMANDS, FROM_FILE, SCHEDULE_FILE, ROUTE_FILE, PNEUMATIC):
        used |= all_keys(tomllib.loads(text))
    assert documented_keys() - used == set()
    assert (consist.TOP_KEYS | consist.VEHICLE_KEYS | consist.SCHEDULE_KEYS | TOML_KEYS
            | {"loco_brake"}) - documented_keys() == set()
    assert {"loco_brake", "pressure_kPa", "position_m", "notch", "brake", "mass_t",
            "radius_m"} <= documented_keys()


def value(train, name):
    """A train parameter's value, or a component's (``cpl1.gap``)."""
    owner, _, key = name.rpartition(".")
    comp = train._children[owner] if owner else train
    return comp.declared_parameters()[key].value


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "cat").mkdir()
    (tmp_path / "cat" / "vehicles.toml").write_text(NOTCHED_CATALOGUE)
    (tmp_path / "route.toml").write_text(ROUTE_FILE)
    for name, text in (("single", SINGLE), ("commands", COMMANDS), ("from_file", FROM_FILE),
                       ("schedule", SCHEDULE_FILE)):
        (tmp_path / f"{name}.toml").write_text(text)
    return tmp_path


def test_every_key_of_the_single_application_file_takes_effect(folder):
    from ltdmodel.components.train.train import Train

    tr = Train.from_toml(folder / "single.toml")
    assert tr.name == "single" and tr.gear_model == "lookup" and tr.start == "equilibrium"
    assert tr.v0 == pytest.approx(10.0) and tr.s0 == 200.0
    assert list(tr.track.distance) == [0.0, 500.0, 520.0, 3000.0]  # route.toml
    assert [t.name for t in tr.types] == ["DL8", "HXD1", "C80", "C80", "C80", "C80", "HXD1"]
    assert tr.has_tail_device and tr.roles == {0: "master", 1: "trailing", 6: "remote"}
    assert [m / 1e3 for m in tr.masses[2:6]] == pytest.approx([20.0, 20.0, 60.0, 75.0])
    expected = {"t_brake": 4.0, "reduction": 60e3, "wave_speed": 240.0, "slave_lag": 3.0,
                "tail_lag": 2.5, "reduction_rate": 25e3, "quick_service": 35e3,
                "quick_service_time": 1.5, "rate_length": 2e9, "rate_exponent": 1.1,
                "apply_time_constant": 7.0, "release_time_constant": 11.0,
                "brake_scale": 0.9, "brake_speed_width": 0.06, "cpl1.gap": 12e-3,
                "cpl6.gap": 12e-3, "stick_damping": 2.5e6, "stick_velocity": 2e-3, "ramp_rate": 0.2,
                "effort1": 6 / 8, "effort_t1": 2.0, "effort2": -0.4, "effort_x2": 600.0,
                "effort_ramp1": 3.0, "effort_ramp2": 50.0, "hbrk1.shoe_force": 50e3}
    assert {k: value(tr, k) for k in expected} == pytest.approx(expected)
    assert [hb.name for hb in tr.hand_brakes] == ["hbrk1"]  # hand_brakes, hand_brake
    assert value(tr, "effort0") == 0.3  # [driving] initial_effort
    assert "gap" not in tr.declared_parameters()  # [couplings] individual: one per coupling


def test_every_key_of_the_brake_command_files_takes_effect(folder):
    from ltdmodel.components.train.brake_commands import BrakeCommand as B
    from ltdmodel.components.train.train import Train

    tr = Train.from_toml(folder / "commands.toml")
    assert tr.brake_commands == [B(1.0, "service", 50e3), B(2.0, "independent", None, 250e3),
                                 B(None, "release", position=400.0), B(30.0, "emergency")]
    assert [b.name for b in tr.loco_brakes] == ["lbrk1"]  # loco_brake = true
    # each curve point reached over its transition from the point on
    assert list(tr.track.curve_distance) == [0.0, 1000.0, 1020.0, 1100.0, 1150.0]
    assert tr.track.cant[-1] == pytest.approx(0.06) and tr.track.radius[-1] == 800.0
    assert tr.track.resistance_formula == "per-degree"
    assert {k: value(tr, k) for k in ("emergency_wave_speed", "release_rate",
                                      "recharge_time_constant")} == pytest.approx(
        {"emergency_wave_speed": 280.0, "release_rate": 6e3, "recharge_time_constant": 25.0})
    tr = Train.from_toml(folder / "from_file.toml")
    assert tr.brake_commands == [B(3.0, "service", 70e3), B(4.0, "independent", None, 150e3),
                                 B(None, "release", position=50.0)]
    assert value(tr, "effort1") == 0.5 and [b.name for b in tr.loco_brakes] == ["lbrk1"]


def test_loco_brake_in_a_file_without_brake_commands_is_an_error(tmp_path):
    from ltdmodel.components.data.consist import load_consist

    from ltdmodel.errors import InputFileError

    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n\n[brake]\nloco_brake = "yes"\n\n[[vehicles]]\ntype = "HXD1"\n')
    with pytest.raises(InputFileError, match=r"^bad.toml, line 4: 'loco_brake' must be true or "
                                             r"false, not 'yes'$"):
        load_consist(path)
    path.write_text('name = "bad"\n\n[brake]\nloco_brake = true\n\n[[vehicles]]\ntype = "HXD1"\n')
    with pytest.raises(InputFileError) as err:
        load_consist(path)
    assert str(err.value) == ("bad.toml, line 4: 'loco_brake = true' needs brake commands "
                              "([[brake.commands]] tables or [[schedule]] entries with a "
                              "'brake' field)")


@pytest.mark.parametrize("section", ["brake", "couplings", "driving"])
def test_every_parameter_key_of_a_section_sets_its_parameter(tmp_path, section):
    """docs/parameters.md's consist keys (components.train.spec): each sets its parameter (SI)."""
    from ltdmodel.components.data.consist import load_consist
    from ltdmodel.components.train.spec import consist_keys

    keys = consist_keys(section)
    lines = [f"{key} = {1.5 + i}" for i, key in enumerate(keys)]
    path = tmp_path / "keys.toml"
    path.write_text(f'name = "keys"\n\n[{section}]\n' + "\n".join(lines)
                    + '\n\n[[vehicles]]\ntype = "HXD1"\n')
    spec = load_consist(path)
    assert spec.params == pytest.approx({name: (1.5 + i) * factor for i, (name, factor)
                                         in enumerate(keys.values())})


def test_the_independent_brake_of_a_consist_file_brakes_the_locomotive_only(tmp_path):
    """loco_brake = true from the file, the calibrated brake: an independent command at 1 s
    takes the locomotive's cylinder first order (8 s) to its pressure; the wagons stay
    released."""
    import math

    from ltdmodel.components.train.train import Train

    path = tmp_path / "independent.toml"
    path.write_text('name = "independent"\n\n[brake]\nmodel = "calibrated"\n'
                    'loco_brake = true\n\n'
                    '[[brake.commands]]\ntime_s = 1.0\nkind = "independent"\n'
                    'pressure_kPa = 300.0\n\n[[vehicles]]\ntype = "HXD1"\n\n'
                    '[[vehicles]]\ntype = "C80"\ncount = 2\n')
    tr = Train.from_toml(path)
    res = tr.simulate(25.0, dt=0.5)
    assert res["lbrk1.p"][-1] == pytest.approx(300e3 * (1 - math.exp(-24.0 / 8.0)), rel=0.02)
    assert max(abs(res[f"{b.name}.p"]).max() for b in tr.brakes) < 1.0  # Pa


def test_individual_names_only_coupling_parameters(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\n[couplings]\nindividual = ["mass"]\n[[vehicles]]\n'
                    'type = "HXD1"\n[[vehicles]]\ntype = "C80"\n')
    from ltdmodel.components.data.consist import load_consist

    from ltdmodel.errors import InputFileError

    with pytest.raises(InputFileError, match=r"bad.toml, line 3: 'individual' must be a list "
                                             r"of names from gap, theta, h1, h2, h3 \(each "
                                             r"coupling its own\), not \['mass'\]"):
        load_consist(path)


CONSIST_HEAD = 'name = "rule"\n\n'
VEHICLES = '[[vehicles]]\ntype = "HXD1"\n\n[[vehicles]]\ntype = "C80"\ncount = 2\n'


@pytest.mark.parametrize("brake, expected", [
    ("", "pneumatic"),                                       # names none: the physics
    ('[brake]\nbrake_scale = 0.9\n\n', "pneumatic"),          # a key both laws have
    ('[brake]\nreduction_kPa = 50.0\n\n', "pneumatic"),       # the single command's too
    ('[brake]\nwave_speed_m_per_s = 250.0\n\n', "calibrated"),  # the calibrated law's
    ('[brake]\napply_time_constant_s = 8.0\n\n', "calibrated"),
    ('[brake]\nmodel = "calibrated"\n\n', "calibrated"),      # named
    ('[brake]\nmodel = "pneumatic"\n\n', "pneumatic"),
])
def test_a_consist_files_brake_model_by_default(tmp_path, brake, expected):
    """A consist file naming no brake model gets the pneumatic brake, unless it gives keys
    of the calibrated law (components.train.spec.CALIBRATED_LAW); a named model wins."""
    from ltdmodel.components.train.train import Train

    path = tmp_path / "rule.toml"
    path.write_text(CONSIST_HEAD + brake + VEHICLES)
    assert load_consist(path).brake_model == expected
    assert Train.from_toml(path).brake_model == expected


def test_a_consist_that_cannot_have_the_pneumatic_brake_keeps_the_calibrated_one(tmp_path):
    """No locomotive to charge the pipe, or a catalogue without [pneumatic] brake data:
    the calibrated brake, as before the default changed (the pneumatic brake would be an
    error for both)."""
    from dataclasses import replace

    from ltdmodel.components.data import catalogue as cat

    rake = tmp_path / "rake.toml"
    rake.write_text(CONSIST_HEAD + '[[vehicles]]\ntype = "C80"\ncount = 3\n')
    assert load_consist(rake).brake_model == "calibrated"
    path = tmp_path / "train.toml"
    path.write_text(CONSIST_HEAD + VEHICLES)
    builtin = cat.builtin_catalogue()
    plain = replace(builtin, brake=replace(builtin.brake, pneumatic=None))
    assert load_consist(path, catalogue=plain).brake_model == "calibrated"
    assert load_consist(path).brake_model == "pneumatic"
