"""The ltd command line: study discovery through entry points, JSON output."""

import json

import pytest

from ltdmodel.cli.ltd import main


def test_cli_prints_several_cases_as_a_json_list(capsys):
    assert main(["run", "bench-test", "--gear", "lookup", "--amplitude", "5", "10",
                 "--json", "--no-plots"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert isinstance(data, list) and [c["amplitude_mm"] for c in data] == [5.0, 10.0]
    assert all(c["max_velocity_kmh"] == pytest.approx(2 * 3.14159265 * 10 * c["amplitude_mm"]
                                                      * 1e-3 * 3.6, rel=1e-6) for c in data)


def test_cli_lists_every_study(capsys):
    assert main(["list"]) == 0
    names = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert {"two-mass", "full-braking", "cycle-braking", "shunting-impact", "bench-test",
            "identify-gear", "sensitivity", "brake-timing"} <= names


def test_cli_reports_a_bad_argument_as_an_error_not_a_traceback(capsys):
    assert main(["run", "full-braking", "--wagons", "1", "--json", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "ltd run full-braking: error: argument --wagons: must be >= 2, got 1" in err


def test_cli_full_braking_with_distributed_power_and_box_tables(capsys):
    """--wagons/--locomotives/--tables reach the train: 12 wagons behind 3 locomotives plus
    the tail device, and the box tables give the softplus run's stop within 0.5 %."""
    runs = {}
    for tables in ("softplus", "box"):
        assert main(["run", "full-braking", "--wagons", "12", "--locomotives", "3", "--tables",
                     tables, "--json", "--no-plots"]) == 0
        runs[tables] = json.loads(capsys.readouterr().out)
    assert runs["box"]["n_vehicles"] == 15
    for key in ("braking_distance_m", "braking_time_s"):
        assert runs["box"][key] == pytest.approx(runs["softplus"][key], rel=5e-3)
    assert main(["run", "full-braking", "--locomotives", "3", "--json", "--no-plots"]) == 2
    assert "error: argument --locomotives: needs --wagons" in capsys.readouterr().err


def test_cycle_braking_tables_option_reaches_every_gear(monkeypatch):
    """cycle-braking's --tables builds every coupling (wagons' wedge or lookup units and the
    locomotives' lookup units) with that table rounding; the default is softplus."""
    import argparse

    from ltdmodel.components.draft_gears.friction_gear import TABLES
    from ltdmodel.studies import cycle_braking

    import ltdmodel as ltd

    class Built(Exception):
        pass

    trains = []

    def capture(train):
        trains.append(train)
        raise Built

    monkeypatch.setattr(ltd, "compile", capture)
    monkeypatch.setenv("LTDMODEL_MODEL_CACHE", "0")  # the Train itself is the test's
    parser = argparse.ArgumentParser()
    cycle_braking.STUDY.add_arguments(parser)
    for argv, tables in ((["--gear", "lookup", "--tables", "box"], "box"), ([], "softplus")):
        args = parser.parse_args(argv)
        args.no_plots = True
        with pytest.raises(Built):
            cycle_braking.run(args)
        couplings = trains[-1].couplings
        assert len(couplings) == 211
        assert all(c.interp is TABLES[tables] for c in couplings), argv
    with pytest.raises(SystemExit):
        parser.parse_args(["--tables", "cubic"])
