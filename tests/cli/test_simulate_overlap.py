"""ltd simulate's files and figures at once: with a core idle, a forked child draws the
figures (with a child of its own) while the run's own process writes the CSV, summary.json
and the report; the same bytes as one after the other, and a figure that fails is still a
warning that loses nothing.  Each run is a process of its own (a fork needs the only
Python thread)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONSIST = ROOT / "studies" / "consists" / "freight_30.toml"

RUN = """
import sys
import ltdmodel.cli.ltd as ltd
from ltdmodel.components.train import run
ltd.default_workers = run.default_workers = lambda: {workers}
import os
drawn = run._figure_file
def figure_file(*args):  # which process drew each figure
    with open("pids.txt", "a") as fh:
        print(os.getpid(), file=fh)
    return drawn(*args)
run._figure_file = figure_file
with open("parent.txt", "w") as fh:
    fh.write(str(os.getpid()))
if {fail}:
    def boom(*args):
        raise RuntimeError("no ink")
    run._envelope = boom
sys.exit(ltd.main(["simulate", {consist!r}, "--t-end", "20", "--csv", "run.csv",
                   "--out", "out", "--json"]))
"""


def simulate(tmp, workers, fail=False):
    tmp.mkdir()
    code = RUN.format(workers=workers, fail=fail, consist=str(CONSIST))
    env = dict(os.environ, PYTHONPATH=str(ROOT))  # this checkout's code, run from tmp
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp, capture_output=True,
                          text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), done.stderr


@pytest.mark.slow
def test_figures_drawn_beside_the_files_are_the_same_bytes(tmp_path):
    one, _ = simulate(tmp_path / "one", 1)
    two, _ = simulate(tmp_path / "two", 2)
    assert (tmp_path / "one" / "run.csv").read_bytes() == (
        tmp_path / "two" / "run.csv").read_bytes()
    assert [Path(f).name for f in two["figures"]] == [Path(f).name for f in one["figures"]]
    assert len(one["figures"]) == 5
    for run, forked in (("one", False), ("two", True)):  # two: a child and its child
        parent = (tmp_path / run / "parent.txt").read_text()
        pids = set((tmp_path / run / "pids.txt").read_text().split())
        assert (parent not in pids) is forked and len(pids) == 1 + forked, (run, parent, pids)
    for f in one["figures"]:
        name = Path(f).name
        assert (tmp_path / "one" / "out" / name).read_bytes() == (
            tmp_path / "two" / "out" / name).read_bytes(), name
    timing = {"build_time_s", "integration_time_s", "postprocess_time_s", "total_time_s",
              "wall_time_s", "compile_time_s", "peak_memory_MB", "cpu_time_s"}
    assert {k: v for k, v in one.items() if k not in timing} == {
        k: v for k, v in two.items() if k not in timing}


@pytest.mark.slow
def test_a_figure_failing_in_the_child_is_a_warning_and_the_files_are_kept(tmp_path):
    two, err = simulate(tmp_path / "two", 2, fail=True)
    warning = ("figure: force_envelope.png (force envelope along the train) was not "
               "drawn: RuntimeError: no ink")
    assert warning in two["warnings"]
    assert f"warning: {warning}" in err
    assert "out/force_envelope.png" not in two["figures"] and len(two["figures"]) == 4
    assert (tmp_path / "two" / "run.csv").stat().st_size > 0
    kept = json.loads((tmp_path / "two" / "out" / "summary.json").read_text())
    assert kept["warnings"] == two["warnings"] and kept["csv"] == "run.csv"
