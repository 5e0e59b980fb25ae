"""``ltd simulate CONSIST.toml`` (issue 12): standard outputs, figures, CSV, warnings."""

import csv
import json

import numpy as np
import pytest

from ltdmodel.cli.ltd import main

SMALL = """
name = "small"
initial_speed_kmh = 30.0
initial_position_m = 100.0

[driving]
initial_effort = 0.5

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 4

[tail]
type = "TAIL"

[[schedule]]
time_s = 3.0
effort = -0.5
"""

ROUTE = """
[gradient]
distance_m = [0.0, 150.0, 160.0, 400.0]
per_mille = [0.0, 0.0, 6.0, 6.0]
"""


@pytest.fixture
def small(tmp_path):
    (tmp_path / "small.toml").write_text(SMALL)
    (tmp_path / "route.toml").write_text(ROUTE)
    return tmp_path


def test_standard_outputs_are_consistent_with_the_time_series(small, capsys):
    out, csv_path = small / "figs", small / "run.csv"
    assert main(["simulate", str(small / "small.toml"), "--route", str(small / "route.toml"),
                 "--t-end", "8", "--dt", "0.05", "--json", "--out", str(out), "--csv",
                 str(csv_path)]) == 0
    r = json.loads(capsys.readouterr().out)
    for key in ("max_draft_kN", "max_draft_coupling", "max_draft_time_s", "max_buff_kN",
                "max_buff_coupling", "max_buff_time_s", "wall_time_s", "compile_time_s",
                "solver_steps", "warnings"):
        assert key in r, key
    assert r["start"] == "equilibrium" and r["n_vehicles"] == 5 and r["solver_steps"] > 0
    with open(csv_path) as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    assert head[0] == "t [s]" and "veh1.v [m/s]" in head and "brk2.p [Pa]" in head
    forces = [i for i, h in enumerate(head) if h.startswith("cpl")]
    assert [head[i] for i in forces] == [f"cpl{k}.f [N]" for k in range(1, 5)]
    F = data[:, forces]
    j, k = np.unravel_index(np.argmax(F), F.shape)
    assert r["max_draft_kN"] == pytest.approx(F[j, k] / 1e3)
    assert r["max_draft_coupling"] == k + 1 and r["max_draft_time_s"] == pytest.approx(data[j, 0])
    j, k = np.unravel_index(np.argmin(F), F.shape)
    assert r["max_buff_kN"] == pytest.approx(-F[j, k] / 1e3)
    assert r["max_buff_coupling"] == k + 1 and r["max_buff_time_s"] == pytest.approx(data[j, 0])
    assert r["envelope_draft_kN"] == pytest.approx(np.maximum(F.max(axis=0), 0) / 1e3)
    assert r["max_draft_position_m"] == pytest.approx(35.222 + 12.0 * (r["max_draft_coupling"]
                                                                      - 1))
    names = {p.rsplit("/", 1)[-1] for p in r["figures"]}
    assert names == {"force_envelope.png", "force_heatmap.png", "speed.png", "pressures.png",
                     "energy.png"}
    assert all((out / n).stat().st_size > 10_000 for n in names)
    # inside the 400 m route all the time (the tail starts at 100 - 83 = 17 m), no over-speed
    assert r["warnings"] == [] and r["overspeed"] == []
    # a route without curves: nothing lateral
    for key in ("max_LV", "max_LV_vehicle", "max_LV_time_s", "max_LV_position_m",
                "max_lateral_coupler_kN"):
        assert key in r and r[key] is None, key


def test_over_speed_and_end_of_route_are_warnings(small, capsys):
    fast = SMALL.replace("initial_speed_kmh = 30.0", "initial_speed_kmh = 99.0").replace(
        "effort = -0.5", "effort = 0.5")
    (small / "fast.toml").write_text(fast)
    assert main(["simulate", str(small / "fast.toml"), "--route", str(small / "route.toml"),
                 "--t-end", "12", "--json", "--no-plots"]) == 0
    r = json.loads(capsys.readouterr().out)
    c80 = next(o for o in r["overspeed"] if o["type"] == "C80")
    assert c80["max_speed_kmh"] == pytest.approx(100.0) and c80["peak_kmh"] > 100.0
    assert c80["vehicles"] == 4 and 0 < c80["time_s"] < 12
    assert any(w.startswith("over-speed: 4 C80 vehicle(s) above their maximum speed 100 km/h")
               for w in r["warnings"])
    assert any(w.startswith("route: the head ran past the end of the route (400 m) at t = ")
               for w in r["warnings"])


def test_all_variables_and_bad_input(small, capsys):
    csv_path = small / "all.csv"
    assert main(["simulate", str(small / "small.toml"), "--t-end", "1", "--no-plots",
                 "--csv", str(csv_path), "--all", "--start", "slack"]) == 0
    text = capsys.readouterr().out
    assert "small: 1 locomotive(s) + 4 wagons + tail device" in text and "(slack start)" in text
    assert "cpl1.stroke [m]" in csv_path.read_text().splitlines()[0]
    (small / "bad.toml").write_text(SMALL.replace("[driving]", "[drivin]"))
    assert main(["simulate", str(small / "bad.toml"), "--no-plots"]) == 2
    assert "ltd simulate: error: bad.toml, line 6: unknown key 'drivin'" in capsys.readouterr().err


def test_catalogue_option_overlays_a_user_folder(small, capsys):
    from tests.components.test_own_train import WAGON

    (small / "cat").mkdir()
    (small / "cat" / "vehicles.toml").write_text(WAGON)
    (small / "mine.toml").write_text(SMALL.replace('type = "C80"', 'type = "C80E"'))
    assert main(["simulate", str(small / "mine.toml"), "--t-end", "1", "--no-plots"]) == 2
    assert "unknown vehicle type 'C80E'" in capsys.readouterr().err
    assert main(["simulate", str(small / "mine.toml"), "--catalogue", str(small / "cat"),
                 "--t-end", "1", "--no-plots", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["n_vehicles"] == 5 and "1 locomotive(s) + 4 wagons" in r["description"]


def test_a_bad_replay_record_is_an_error_naming_file_and_line(small, capsys):
    (small / "rec.csv").write_text("time_s,speed_kmh\n0,30\n1,x\n")
    assert main(["simulate", str(small / "small.toml"), "--replay", str(small / "rec.csv"),
                 "--no-plots"]) == 2
    assert capsys.readouterr().err == (f"ltd simulate: error: {small / 'rec.csv'}, line 3: "
                                       "speed_kmh: 'x' is not a number\n")


SMALL_ON_THE_CURVE = """
name = "small_curve"
initial_speed_kmh = 40.0
initial_position_m = 3960.0

[driving]
initial_effort = -0.8

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 3
"""


@pytest.mark.slow
def test_a_small_train_on_the_real_train_route_reports_lateral_forces(tmp_path, capsys):
    """studies/consists/real_train_route.toml: a small train under dynamic brake in the
    5-degree curve (350 m, 75 mm cant) is in buff, and the JSON has the lateral keys."""
    from pathlib import Path

    route = Path(__file__).resolve().parents[2] / "studies/consists/real_train_route.toml"
    (tmp_path / "small.toml").write_text(SMALL_ON_THE_CURVE)
    assert main(["simulate", str(tmp_path / "small.toml"), "--route", str(route),
                 "--t-end", "10", "--dt", "0.1", "--json", "--no-plots"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["max_buff_kN"] > 50 and r["max_LV"] is not None
    assert 0.0 < r["max_LV"] < 1.0 and r["max_LV_vehicle"] in (1, 2, 3, 4)
    assert 3900.0 < r["max_LV_position_m"] < 4600.0 and 0.0 <= r["max_LV_time_s"] <= 10.0
    # buff on the curve: about the buff force times the coupler angle (2 b + c) / (2 R)
    assert 0.5 * r["max_buff_kN"] * 0.02 < r["max_lateral_coupler_kN"] < r["max_buff_kN"]
    assert not [w for w in r["warnings"] if w.startswith("curving")]


@pytest.mark.slow
def test_replay_runs_the_record_and_reports_the_servo(small, capsys):
    """--replay: the run lasts the record, the head ends at its last speed, and the summary
    names the record and the servo's largest force."""
    rows = [(0.25 * i, 30.0 - 2.0 * 0.25 * i) for i in range(21)]  # 30 -> 20 km/h in 5 s
    (small / "rec.csv").write_text("time_s,speed_kmh\n"
                                   + "".join(f"{t},{v}\n" for t, v in rows))
    assert main(["simulate", str(small / "small.toml"), "--replay", str(small / "rec.csv"),
                 "--dt", "0.05", "--json", "--no-plots"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["t_end_s"] == 5.0 and r["replay"] == str(small / "rec.csv")
    assert r["final_speed_kmh"] == pytest.approx(20.0, abs=0.01)
    assert r["initial_speed_kmh"] == pytest.approx(30.0, abs=1e-9)
    assert r["replay_max_force_kN"] > 0 and r["replay_max_error_m"] < 1e-3


def test_a_csv_writer_that_is_not_one_is_an_error_before_the_run(small, capsys,
                                                                monkeypatch):
    monkeypatch.setenv("LTDMODEL_CSV_WRITER", "fast")
    assert main(["simulate", str(small / "small.toml"), "--t-end", "1", "--no-plots",
                 "--csv", str(small / "run.csv")]) == 2
    assert capsys.readouterr().err == (
        "ltd simulate: error: to_csv: CSV writer 'fast' is not one of auto, arrow, python "
        "(writer= or LTDMODEL_CSV_WRITER)\n")
    assert not (small / "run.csv").exists()
