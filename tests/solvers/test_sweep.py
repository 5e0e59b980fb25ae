"""Scenario sweeps (ltdmodel.solvers.sweep): the same rows in this process, in local worker
processes and on a Dask cluster; failures recorded; lost workers cost no rows."""

import json
import os
import threading
import time
from csv import DictReader
from pathlib import Path

import numpy as np
import pytest

import ltdmodel as ltd
from ltdmodel.cli.ltd import main
from ltdmodel.cli.registry import StudyTarget
from ltdmodel.errors import ModelError
from ltdmodel.solvers.sweep import ModelTarget, grid, samples, sweep

IMPACT = StudyTarget("shunting-impact", ("--gear", "wedge"))
METRICS = ("max_coupler_force_kN", "max_stroke_mm", "energy_absorbed_kJ", "solver_steps")


def eight_scenarios():
    return [{"impacting.v": v, "unit.h1": h} for v in (1.2, 1.6, 1.9, 2.2)
            for h in (0.10, 0.12)]


def metrics(rows):
    return [[r["scenario"]] + [r[m] for m in METRICS] for r in rows]


def test_grid_is_a_full_factorial_and_samples_are_reproducible():
    g = grid(a=(0.0, 1.0, 3), b="10:20:2")
    assert g == [{"a": a, "b": b} for a in (0.0, 0.5, 1.0) for b in (10.0, 20.0)]
    names = [f"veh{k}.mass" for k in range(1, 6)] + ["h1"]
    s1 = samples(4, 7, names, **{"veh*.mass": "normal:1e5:1e3", "h1": "uniform:0.1:0.2"})
    s2 = samples(4, 7, names, **{"veh*.mass": "normal:1e5:1e3", "h1": "uniform:0.1:0.2"})
    assert s1 == s2 and len(s1) == 4
    assert set(s1[0]) == set(names)  # the pattern drew every wagon's mass
    masses = np.array([[s[n] for n in names[:5]] for s in s1])
    assert len(np.unique(masses)) == masses.size  # each wagon drawn independently
    assert samples(4, 8, names, h1="uniform:0.1:0.2") != samples(4, 7, names,
                                                                  h1="uniform:0.1:0.2")
    with pytest.raises(ModelError, match=r"must be START:STOP:N"):
        grid(a="1:2")
    with pytest.raises(ModelError, match=r"normal:MEAN:STD or uniform:LOW:HIGH"):
        samples(2, 0, names, h1="gauss:1:2")
    with pytest.raises(ModelError, match=r"matches no parameter"):
        samples(2, 0, names, **{"cpl*.gap": "normal:0.01:0.001"})


@pytest.fixture(scope="module")
def inline_rows():
    return sweep(IMPACT, eight_scenarios(), "inline").rows


def test_the_rows_are_the_same_in_process_and_in_local_processes(inline_rows):
    local = sweep(IMPACT, eight_scenarios(), workers=2)
    assert metrics(local.rows) == metrics(inline_rows)
    assert len({r["worker_pid"] for r in local.rows}) == 2  # both workers took part
    # and they are what the study itself gives (the first row, a plain run)
    model, evaluate = IMPACT.prepare()
    again = evaluate({"unit.h1": 0.10}, {"impacting.v": 1.2})
    assert again["max_coupler_force_kN"] == inline_rows[0]["max_coupler_force_kN"]


def test_the_rows_are_the_same_on_a_dask_cluster(inline_rows):
    distributed = pytest.importorskip("distributed")  # the test extra installs it
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = sweep(IMPACT, eight_scenarios(), client)
    assert res.executor == "dask"
    assert metrics(res.rows) == metrics(inline_rows)


def test_a_failing_scenario_is_recorded_and_the_others_complete(inline_rows):
    bad = eight_scenarios()[:3]
    bad[1] = {"impacting.v": 1.6, "unit.h1": 0.5}  # h1 + h2 > tan(theta): self-locking
    res = sweep(IMPACT, bad, "inline")
    assert [r["status"] for r in res.rows] == ["ok", "failed", "ok"]
    assert "self-locking" in res.rows[1]["error"] and "h1" in res.rows[1]["error"]
    assert res.summary()["failed"] == 1
    assert metrics([res.rows[0]]) == metrics([inline_rows[0]])


def _two_masses():
    from ltdmodel.modelling.translational import Mass, Spring

    sim = ltd.System("pair")
    a, b = sim.add(Mass("a", m=1e3, v0=1.0)), sim.add(Mass("b", m=1e3))
    s = sim.add(Spring("s", c=1e6))
    sim.connect(a.flange_b, s.flange_a)
    sim.connect(s.flange_b, b.flange_a)
    return sim


def _peak_or_die(res):
    """Kills its own worker process the first time it runs scenario c = 2e6 (a marker file
    says whether it already has), as a lost machine would."""
    marker = Path(os.environ["LTD_SWEEP_TEST_MARKER"])
    if res.param("s.c") == 2e6 and not marker.exists():
        marker.write_text("died once")
        os._exit(1)
    return {"max_coupler_force_kN": float(-res["s.f"].min() / 1e3)}


def test_a_lost_local_worker_costs_no_rows(tmp_path, monkeypatch):
    monkeypatch.setenv("LTD_SWEEP_TEST_MARKER", str(tmp_path / "marker"))
    target = ModelTarget(_two_masses, np.linspace(0, 0.2, 201), _peak_or_die)
    scenarios = grid(**{"s.c": (1e6, 4e6, 4)})
    res = sweep(target, scenarios, workers=2)
    assert (tmp_path / "marker").exists()  # a worker did die
    assert res.resubmitted >= 1 and not res.failures
    # peak force of two equal masses through a spring: v0 sqrt(k m / 2)
    expect = [1.0 * np.sqrt(s["s.c"] * 1e3 / 2) / 1e3 for s in scenarios]
    got = [r["max_coupler_force_kN"] for r in res.rows]
    np.testing.assert_allclose(got, expect, rtol=2e-3)


def test_killing_a_dask_worker_mid_sweep_loses_no_rows(inline_rows):
    distributed = pytest.importorskip("distributed")
    scenarios = eight_scenarios() * 2
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        box = {}
        worker = threading.Thread(target=lambda: box.update(res=sweep(IMPACT, scenarios,
                                                                      client)))
        worker.start()
        time.sleep(6.0)  # both workers have built the model and are running scenarios
        os.kill(pids[0], 9)
        worker.join(300)
    res = box["res"]
    assert len(res.rows) == 16 and not res.failures
    assert metrics(res.rows[:8]) == metrics(inline_rows)
    assert [r[m] for r in res.rows[8:] for m in METRICS] == \
        [r[m] for r in inline_rows for m in METRICS]


def test_ltd_sweep_prints_the_summary_and_writes_the_rows(tmp_path, capsys):
    csv = tmp_path / "rows.csv"
    code = main(["sweep", "shunting-impact", "--grid", "impacting.v=1.2:2.2:3", "--inline",
                 "--json", "--csv", str(csv), "--out", str(tmp_path), "--", "--gear",
                 "lookup"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scenarios"] == 3 and summary["failed"] == 0
    lines = csv.read_text().splitlines()
    assert len(lines) == 4 and lines[0].startswith("scenario,impacting.v")
    peaks = [float(line.split(",")[lines[0].split(",").index("max_coupler_force_kN")])
             for line in lines[1:]]
    assert summary["worst"] == max(peaks) and peaks == sorted(peaks)  # faster hits harder
    assert (tmp_path / "sweep_histogram.png").exists()
    assert main(["sweep", "shunting-impact", "--grid", "unit.hh=0:1:2", "--inline"]) == 2
    assert "no parameter 'unit.hh'" in capsys.readouterr().err


def test_a_sweep_over_a_consist_file_runs_like_one_over_a_study(tmp_path, capsys):
    """``ltd sweep CONSIST.toml --route FILE`` (a user's train, route and schedule): each row
    is what ``ltd simulate`` reports for that consist with the scenario's parameters."""
    from tests.cli.test_simulate_cli import ROUTE, SMALL

    (tmp_path / "small.toml").write_text(SMALL)
    (tmp_path / "route.toml").write_text(ROUTE)
    csv = tmp_path / "rows.csv"
    code = main(["sweep", str(tmp_path / "small.toml"), "--route", str(tmp_path / "route.toml"),
                 "--t-end", "30", "--grid", "effort1=-0.9:-0.5:2", "--inline", "--json",
                 "--csv", str(csv)])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scenarios"] == 2 and summary["failed"] == 0
    with open(csv, newline="") as fh:
        rows = list(DictReader(fh))
    assert {"effort1", "max_draft_kN", "max_buff_kN", "max_buff_coupling"} <= set(rows[0])
    buff = [float(r["max_buff_kN"]) for r in rows]
    assert buff[0] > 1.5 * buff[1]  # 90 % dynamic brake bunches the train harder than 50 %
    # the second scenario is the consist's own schedule (effort -0.5 from 3 s): ltd simulate
    assert main(["simulate", str(tmp_path / "small.toml"), "--route",
                 str(tmp_path / "route.toml"), "--t-end", "30", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert buff[1] == pytest.approx(plain["max_buff_kN"], rel=1e-9)


def _four_wagons():
    from ltdmodel.components.train.train import Train

    return Train("four", ["HXD1"] + ["C80"] * 4, v0=1.0, individual=("h1", "gap"),
                 params={"effort0": -0.3})


def _peak(res):
    F = np.array([res[f"cpl{k}.f"] for k in range(1, 5)])
    return {"max_coupler_force_kN": float(np.abs(F).max() / 1e3)}


def test_per_wagon_parameters_are_drawn_independently_and_reduce_to_the_shared_train():
    """individual=("h1", "gap"): every coupling has its own h1 and gap (cpl{k}.h1), a
    pattern draws each independently, and all of them at the train-wide default give
    exactly the train with one shared h1."""
    from ltdmodel.components.train.train import Train

    t = np.linspace(0, 8, 81)
    target = ModelTarget(_four_wagons, t, _peak, {"reltol": 1e-6, "abstol": 1e-8})
    model, _ = target.prepare()
    drawn = samples(3, 5, model.parameter_names, **{"cpl*.h1": "uniform:0.25:0.33"})
    assert sorted(drawn[0]) == [f"cpl{k}.h1" for k in range(1, 5)]
    assert len({round(v, 12) for v in drawn[0].values()}) == 4
    res = sweep(target, drawn + [{}], "inline")
    assert not res.failures
    shared = Train("four", ["HXD1"] + ["C80"] * 4, v0=1.0, params={"effort0": -0.3})
    plain = ltd.simulate(ltd.compile(shared), t, reltol=1e-6, abstol=1e-8)
    assert res.rows[-1]["max_coupler_force_kN"] == pytest.approx(
        _peak(plain)["max_coupler_force_kN"], rel=1e-9)
    assert len({round(r["max_coupler_force_kN"], 6) for r in res.rows}) == 4


def _threads_of_the_run(res):
    """The threads the compiled residual and Jacobian ran on (ltdmodel.codegen.library)."""
    from ltdmodel.codegen import library

    return {"threads": library.threads(), "peak_kN": float(-res["s.f"].min() / 1e3)}


def test_sweep_workers_run_the_compiled_calls_on_one_thread(monkeypatch):
    """Two worker processes already fill two cores: each runs with LTDMODEL_THREADS 1,
    whatever this process's setting; inline, the setting stays."""
    monkeypatch.setenv("LTDMODEL_THREADS", "2")
    target = ModelTarget(_two_masses, np.linspace(0, 0.05, 51), _threads_of_the_run)
    scenarios = grid(**{"s.c": (1e6, 2e6, 2)})
    assert [r["threads"] for r in sweep(target, scenarios, workers=2).rows] == [1, 1]
    assert [r["threads"] for r in sweep(target, scenarios, "inline").rows] == [2, 2]
