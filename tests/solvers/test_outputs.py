"""Outputs on demand (issue 23): a Result keeps x, z, p and computes the names asked for,
in chunks of output times (ltdmodel/solvers/outputs.py); its exports; the run times of
the JSON summaries (ltdmodel/solvers/timing.py)."""

import csv
import io
import json
import math
import os
from decimal import Decimal

import casadi as ca
import numpy as np
import pytest

import ltdmodel as ltd
from ltdmodel.cli.ltd import main
from ltdmodel.solvers.forked import can_fork
from ltdmodel.solvers.outputs import Selection


@pytest.fixture(scope="module")
def run():
    """A small braked train (3 vehicles and a tail device) on a graded route, 2 s on a
    10 ms grid."""
    from ltdmodel.components.train.train import Train
    from ltdmodel.components.vehicles.track import Track

    route = Track(distance=[0.0, 100.0, 120.0, 1000.0], gradient=[0.0, 0.0, 6.0, 6.0])
    train = Train.from_types(["HXD1", "C80", "C80", "TAIL"], gear="wedge", v0=10.0,
                             track=route, s0=110.0,
                             params={"reduction": 170e3, "stick_damping": 3e6})
    model = ltd.compile(train)
    t = np.linspace(0.0, 2.0, 201)
    return train, ltd.simulate(model, t, reltol=1e-4, abstol=1e-5)


def full_evaluation(res):
    """Every observable at every output time as Result.values computed it before: one
    Function.map(n) of the model's whole observable function over the grid."""
    m, n = res.model, res.t.size
    f = m.observable_function().map(n)
    return np.asarray(f(res.x, res.z, np.repeat(res.p[:, None], n, axis=1), res.t[None, :]))


def test_on_demand_values_are_the_full_evaluation_for_every_observable(run):
    _, res = run
    old = full_evaluation(res)
    fresh = ltd.simulate(res.model, res.t, reltol=1e-4, abstol=1e-5)  # nothing memoised
    new = fresh.evaluate(fresh.names)
    assert new.shape == old.shape == (len(fresh.names), res.t.size)
    np.testing.assert_allclose(new, old, rtol=1e-13, atol=1e-9)
    for k in (0, len(fresh.names) // 2, len(fresh.names) - 1):  # one name at a time too
        np.testing.assert_allclose(fresh[fresh.names[k]], old[k], rtol=1e-13, atol=1e-9)


@pytest.mark.parametrize("chunk", [1, 7, 64, 200, 201, 1000])
def test_any_chunk_size_gives_the_same_values_and_is_honoured(run, chunk):
    train, res = run
    names = ["s_head", "veh1.v"] + train.coupling_force_names() + ["power_draft_gears",
                                                                   "reduction"]
    reference = res.selection(names, chunk=res.t.size).evaluate(res)
    sel = Selection(res.model, names, chunk)
    widths = [b - a for a, b, Y in sel.chunks(res) if Y.shape[1] <= chunk]
    assert sum(widths) == res.t.size and max(widths) <= chunk
    assert sel.calls == math.ceil(res.t.size / chunk)  # one evaluation per chunk
    for threads in (1, 3):  # chunks evaluated in worker threads, each with its buffers
        sel = Selection(res.model, names, chunk, threads=threads)
        np.testing.assert_array_equal(sel.evaluate(res), reference)
        assert sel.calls == math.ceil(res.t.size / chunk)
    np.testing.assert_array_equal(reference[-1], res.param("reduction"))


def maxwell_chain():
    """Two masses joined by a spring and a damper in series: the node between them has no
    mass, so its velocity is an algebraic variable."""
    from ltdmodel.modelling.translational import Damper, Mass, Spring

    sys = ltd.System("maxwell")
    m1, m2 = sys.add(Mass("m1", m=1000.0, v0=1.0)), sys.add(Mass("m2", m=1000.0))
    spring, damper = sys.add(Spring("spring", c=1e6)), sys.add(Damper("damper", d=1e4))
    sys.connect(m1.flange_b, spring.flange_a)
    sys.connect(spring.flange_b, damper.flange_a)
    sys.connect(damper.flange_b, m2.flange_a)
    return ltd.compile(sys)


def test_states_algebraics_and_parameters_need_no_evaluation():
    model = maxwell_chain()
    assert model.alg_names == ["spring.flange_b.v"]
    res = ltd.simulate(model, np.linspace(0.0, 0.1, 101))
    sel = Selection(model, ["m1.v", "spring.flange_b.v", "damper.d"], 16)
    Y = sel.evaluate(res)
    assert sel.calls == 0 and sel.expressions == []
    np.testing.assert_array_equal(Y[0], res.x[model.state_names.index("m1.v")])
    np.testing.assert_array_equal(Y[1], res.z[0])
    np.testing.assert_array_equal(Y[2], 1e4)
    # and the algebraic variable is what the full evaluation gives, with the rest
    np.testing.assert_allclose(res.evaluate(res.names), full_evaluation(res), rtol=1e-13,
                               atol=1e-12)


def test_an_unknown_name_is_an_error_that_suggests(run):
    _, res = run
    with pytest.raises(ltd.ModelError, match=r"has no variable or output 'cpl1.ff' "
                                             r"\(did you mean 'cpl1.f'"):
        res.evaluate(["cpl1.ff"])


def test_kept_rows_stay_within_the_size_of_the_state_trajectory(run):
    _, res = run
    res = ltd.simulate(res.model, res.t, reltol=1e-4, abstol=1e-5)
    res.evaluate(res.names)
    kept = sum(y.size for y in res._memo.values())
    assert 0 < kept <= res.x.size
    assert len(res._memo) < len(res.names)  # not every observable is kept


def old_csv(res, names):
    """The CSV text as Result.to_csv wrote it before (the csv module, Python rows)."""
    info = res.model.info
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(["t [s]"] + [f"{n} [{info[n].unit}]" if n in info else n for n in names])
    w.writerows(np.vstack([res.t] + [full_evaluation(res)[res.model.observable_index(n)]
                                     for n in names]).T.tolist())
    return fh.getvalue()


def test_the_python_csv_is_the_old_text_and_reads_back_to_the_same_doubles(run, tmp_path,
                                                                          monkeypatch):
    from ltdmodel.solvers import result as result_mod

    monkeypatch.setattr(result_mod, "CSV_ROWS", 5)  # blocks of rows within the chunks
    train, res = run
    names = ["veh1.v", "veh2.v"] + train.coupling_force_names() + ["brk2.p", "power_traction"]
    path = tmp_path / "run.csv"
    res.to_csv(path, names, chunk=13, writer="python")
    text = path.read_bytes().decode()
    assert text == old_csv(res, names)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], res.t)
    np.testing.assert_array_equal(data[:, 1:].T, res.evaluate(names))


def shortest_digits(text):
    """The sign, digits and exponent of a number's text, trailing zeros dropped: the
    same for "1e-05" and "0.00001", for "5.0" and "5"."""
    return Decimal(text).normalize().as_tuple()


def test_the_arrow_csv_has_the_old_header_rows_and_shortest_digits(run, tmp_path,
                                                                   monkeypatch):
    """pyarrow's writer: the same header and rows as the old text, each number with the
    same shortest digits as Python's repr (its notation may differ: "5", "1e-7")."""
    from ltdmodel.solvers import result as result_mod

    pytest.importorskip("pyarrow")
    monkeypatch.setattr(result_mod, "CSV_ROWS", 5)  # blocks of rows within the chunks
    train, res = run
    names = ["veh1.v", "veh2.v"] + train.coupling_force_names() + ["brk2.p", "power_traction"]
    res.to_csv(tmp_path / "run.csv", names, chunk=13, writer="arrow")
    new = (tmp_path / "run.csv").read_bytes().decode().split("\r\n")
    old = old_csv(res, names).split("\r\n")
    assert new[0] == old[0] and len(new) == len(old) == res.t.size + 2 and new[-1] == ""
    for a, b in zip(new[1:-1], old[1:-1]):
        assert [shortest_digits(x) for x in a.split(",")] == [
            shortest_digits(x) for x in b.split(",")]
    assert any(a != b for a, b in zip(new, old))  # "0" where repr wrote "0.0", at least
    data = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], res.t)
    np.testing.assert_array_equal(data[:, 1:].T, res.evaluate(names))


SPECIAL = [0.0, -0.0, 5.0, 0.1, 1e-5, 1e-7, 1e16, 1.2345678901234568e+17, 1e22, -2.5e-300,
           5e-324, 1.7976931348623157e308, np.pi, np.nextafter(1.0, 2.0), np.nan, np.inf,
           -np.inf]


@pytest.mark.parametrize("writer", ["python", "arrow"])
def test_every_double_reads_back_bit_for_bit(run, tmp_path, writer):
    """Zeros' signs, subnormals, the extremes, NaN and infinities: float(text) is the
    value (the states of a Result made of them, written by each writer)."""
    if writer == "arrow":
        pytest.importorskip("pyarrow")
    from ltdmodel.solvers.result import Result

    _, res = run
    n = len(SPECIAL)
    X = np.zeros((res.model.nx, n))
    X[0] = SPECIAL
    X[1] = SPECIAL[::-1]
    special = Result(res.model, np.arange(n) * 0.1, X, np.zeros((res.model.nz, n)), res.p,
                     stats={}, wall_time=0.0, build_time=0.0, options={})
    names = res.model.state_names[:2]
    special.to_csv(tmp_path / "s.csv", names, writer=writer)
    rows = (tmp_path / "s.csv").read_text().splitlines()[1:]
    got = np.array([[float(x) for x in r.split(",")] for r in rows]).T
    for written, value in zip(got, [special.t, X[0], X[1]]):
        assert np.array_equal(written, value, equal_nan=True)
        assert np.array_equal(np.signbit(written), np.signbit(value))


def test_the_csv_writer_auto_is_arrow_with_pyarrow_else_python(run, tmp_path, monkeypatch):
    import sys

    from ltdmodel.solvers.result import csv_rows

    pytest.importorskip("pyarrow")
    train, res = run
    names = ["veh1.v"] + train.coupling_force_names()
    assert csv_rows("auto").__name__ == "_arrow_rows"
    monkeypatch.setenv("LTDMODEL_CSV_WRITER", "python")
    assert csv_rows().__name__ == "_python_rows"
    monkeypatch.delenv("LTDMODEL_CSV_WRITER")
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # as if not installed
    res.to_csv(tmp_path / "auto.csv", names)
    assert (tmp_path / "auto.csv").read_bytes().decode() == old_csv(res, names)
    with pytest.raises(ltd.ModelError) as err:
        res.to_csv(tmp_path / "arrow.csv", names, writer="arrow")
    assert str(err.value) == ("to_csv: the CSV writer 'arrow' needs pyarrow: pip install "
                              "pyarrow (or the tables extra), or writer 'python'")
    monkeypatch.setenv("LTDMODEL_CSV_WRITER", "fast")
    with pytest.raises(ltd.ModelError) as err:
        res.to_csv(tmp_path / "bad.csv", names)
    assert str(err.value) == ("to_csv: CSV writer 'fast' is not one of auto, arrow, python "
                              "(writer= or LTDMODEL_CSV_WRITER)")


def test_npz_and_dataframe_hold_the_same_values(run, tmp_path):
    train, res = run
    names = ["veh1.v"] + train.coupling_force_names()
    res.to_npz(tmp_path / "r.npz", names)
    z = np.load(tmp_path / "r.npz")
    assert sorted(z.files) == sorted(["t"] + names)
    for n, y in zip(names, res.evaluate(names)):
        np.testing.assert_array_equal(z[n], y)
    pd = pytest.importorskip("pandas")
    df = res.to_dataframe(names)
    assert isinstance(df, pd.DataFrame) and list(df.columns) == names
    np.testing.assert_array_equal(df.index.to_numpy(), res.t)
    np.testing.assert_array_equal(df[names[1]].to_numpy(), res[names[1]])


SMALL = """
name = "small"
initial_speed_kmh = 30.0

[driving]
initial_effort = 0.5

[[vehicles]]
type = "HXD1"

[[vehicles]]
type = "C80"
count = 2
"""


def test_the_summary_has_consistent_run_times(tmp_path, capsys):
    (tmp_path / "small.toml").write_text(SMALL)
    assert main(["simulate", str(tmp_path / "small.toml"), "--t-end", "4", "--json",
                 "--no-plots", "--csv", str(tmp_path / "run.csv")]) == 0
    r = json.loads(capsys.readouterr().out)
    parts = [r[k] for k in ("build_time_s", "integration_time_s", "postprocess_time_s")]
    assert all(v > 0 for v in parts)
    assert r["total_time_s"] >= sum(parts) - 0.005  # each rounded to the millisecond
    assert r["wall_time_s"] == pytest.approx(r["integration_time_s"], abs=5e-4)
    assert r["compile_time_s"] == pytest.approx(r["build_time_s"], abs=5e-4)
    assert 20 < r["peak_memory_MB"] < 1e5


def test_a_long_heat_map_keeps_every_peak_in_its_bins():
    from ltdmodel.components.train.run import peak_bins

    t = np.arange(10.0)
    F = np.array([[1.0, -5.0, 2.0, 3.0, 0.0, 0.0, 7.0, -8.0, 1.0, 1.0],
                  [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]])
    tb, G = peak_bins(t, F, columns=4)  # bins of 3 times, the last padded with its own
    np.testing.assert_array_equal(tb, [0.0, 3.0, 6.0, 9.0])
    np.testing.assert_array_equal(G, [[-5.0, 3.0, -8.0, 1.0], [1.0, 0.0, 0.0, -2.0]])
    assert peak_bins(t, F, columns=10)[1] is F  # short runs: every time drawn


def test_a_study_without_a_build_time_reports_only_what_it_measured(capsys):
    assert main(["run", "two-mass", "--json", "--no-plots"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["total_time_s"] >= r["wall_time_s"] > 0 and r["peak_memory_MB"] > 20
    # two-mass gives no compile_time_s: no build / integration split is invented for it
    assert r["build_time_s"] is r["integration_time_s"] is r["postprocess_time_s"] is None


# ---- the numpy path (ltdmodel/solvers/vectorised.py), one pass, two processes ----------


def test_the_numpy_path_gives_the_vms_values_for_every_observable(run):
    _, res = run
    names = res.names
    fast = Selection(res.model, names, backend="numpy")
    slow = Selection(res.model, names, backend="VM")
    Y, R = fast.evaluate(res), slow.evaluate(res)
    assert (fast.backend, slow.backend) == ("numpy", "VM") and fast.calls == 1
    assert np.array_equal(Y, R, equal_nan=True)
    assert np.array_equal(np.signbit(Y), np.signbit(R))  # the zeros' signs too


def test_numpy_values_unlike_the_vms_are_not_used(run, monkeypatch):
    from ltdmodel.solvers.vectorised import Program

    _, res = run
    names = ["veh1.v", "cpl1.f", "cpl2.f", "power_draft_gears"]
    reference = Selection(res.model, names, backend="VM").evaluate(res)
    call = Program.__call__
    monkeypatch.setattr(Program, "__call__", lambda self, inputs, n: call(self, inputs, n)
                        * (1 + 1e-15))
    sel = Selection(res.model, names, backend="numpy")
    np.testing.assert_array_equal(sel.evaluate(res), reference)
    assert (sel.backend, sel.backend_reason) == (
        "VM", "the numpy program's values differ from the VM's")


def test_the_summary_makes_one_pass_over_the_run(run, monkeypatch):
    """Everything the summary reads over every time in one chunked pass (Selection.reduce),
    none by Result.evaluate; the brake pipes only from the first brake command on, until
    each has dropped; and its parts on their own give what they give in the summary."""
    from ltdmodel.components.train.energy import energy_MJ
    from ltdmodel.components.train.lateral import lateral_summary
    from ltdmodel.components.train.outputs import brake_timing
    from ltdmodel.components.train.run import summarise

    train, res = run
    fresh = ltd.simulate(res.model, res.t, reltol=1e-4, abstol=1e-5)
    passes, evaluated, pipe_times = [], [], []
    reduce, chunks = Selection.reduce, Selection.chunks
    evaluate = type(fresh).evaluate

    def counted_chunks(self, res, start=0, stop=None):
        for a, b, Y in chunks(self, res, start, stop):
            if "brk2.reduction" in self.names:
                pipe_times.extend(range(a, b))
            yield a, b, Y

    monkeypatch.setattr(Selection, "reduce", lambda self, *a, **k: passes.append(
        list(self.names)) or reduce(self, *a, **k))
    monkeypatch.setattr(Selection, "chunks", counted_chunks)
    monkeypatch.setattr(type(fresh), "evaluate", lambda self, names, chunk=None: evaluated
                        .append(list(names)) or evaluate(self, names, chunk))
    summary = summarise(train, fresh)
    assert len(passes) == 1 and "power_draft_gears" in passes[0] and evaluated == []
    # the pipes at the first time, then from the brake command until the last valve's
    # pipe is PIPE_DROP down, not to the end of the run
    t0, last = fresh.param("t_brake"), max(summary["pipe_drop_time_s"])
    assert pipe_times[0] == 0 and pipe_times[1] == np.searchsorted(fresh.t, t0)
    assert max(pipe_times) < fresh.t.size - 1 and fresh.t[max(pipe_times)] >= t0 + last
    # the parts given the rows give what they compute on their own
    monkeypatch.undo()
    alone = ltd.simulate(res.model, res.t, reltol=1e-4, abstol=1e-5)
    timing = brake_timing(train, alone)
    assert {k: summary[k] for k in timing} == timing
    assert summary["energy_MJ"] == energy_MJ(alone)
    lateral, _ = lateral_summary(train, alone)
    assert {k: summary[k] for k in lateral} == lateral


def test_a_csv_made_by_two_processes_is_the_same_file(run, tmp_path):
    train, res = run
    names = ["veh1.v"] + train.coupling_force_names() + ["power_traction"]
    res.to_csv(tmp_path / "one.csv", names, workers=1)
    res.to_csv(tmp_path / "two.csv", names, chunk=17, workers=2)
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.csv", "two.csv"]


def test_a_short_evaluation_takes_the_vm_a_long_one_numpy(run):
    """Building the numpy program pays only over OUTPUT_NUMPY_MIN_TIMES output times."""
    from ltdmodel.config import OUTPUT_NUMPY_MIN_TIMES
    from ltdmodel.solvers.result import Result

    _, res = run
    short = Selection(res.model, ["cpl1.f"])
    short.evaluate(res)
    assert short.backend == "VM" and short.backend_reason == (
        f"{res.t.size} output times, fewer than OUTPUT_NUMPY_MIN_TIMES "
        f"({OUTPUT_NUMPY_MIN_TIMES}): the VM costs less than building the numpy program")
    n = OUTPUT_NUMPY_MIN_TIMES
    long = Result(res.model, np.linspace(0.0, 2.0, n), np.repeat(res.x[:, :1], n, axis=1),
                  np.repeat(res.z[:, :1], n, axis=1), res.p, stats={}, wall_time=0.0,
                  build_time=0.0, options={})
    sel = Selection(res.model, ["cpl1.f"])
    y = sel.evaluate(long)
    assert sel.backend == "numpy"
    np.testing.assert_array_equal(y, Selection(res.model, ["cpl1.f"], backend="VM")
                                  .evaluate(long))


def test_a_csv_part_whose_worker_failed_is_written_here(run, tmp_path, monkeypatch):
    """A forked part that fails for another reason than the file (its process died, say)
    is made again in this process: the same file, no error."""
    from ltdmodel.solvers import result as result_mod

    train, res = run
    names = ["veh1.v"] + train.coupling_force_names()
    res.to_csv(tmp_path / "one.csv", names, workers=1)
    real = result_mod.in_forks

    def a_worker_dies(tasks, workers):
        done = real(tasks[:1], 1)
        return done + [RuntimeError("worker process 12345 failed")] * (len(tasks) - 1)

    monkeypatch.setattr(result_mod, "can_fork", lambda: True)
    monkeypatch.setattr(result_mod, "in_forks", a_worker_dies)
    res.to_csv(tmp_path / "two.csv", names, workers=2)
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()


def test_idle_cores_since_the_mark_count_this_process_busy():
    """forked.idle_cores: the machine's idle time since mark_idle; a core this process
    keeps busy is not idle (Linux /proc/stat), and the measure stays within [0, cores]."""
    import os
    import time

    from ltdmodel.solvers import forked

    if forked.cpu_times() is None:
        pytest.skip("no /proc/stat on this system")
    forked.mark_idle()
    end = time.perf_counter() + 0.3
    while time.perf_counter() < end:  # one core busy
        pass
    idle = forked.idle_cores()
    cores = os.cpu_count() or 1
    assert 0.0 <= idle <= cores - 0.5, idle


@pytest.mark.parametrize("backend", ["numpy", "VM"])
def test_an_evaluation_split_over_two_processes_gives_the_same_values(run, monkeypatch,
                                                                       backend):
    """Selection.evaluate(workers=2): the second half of the times evaluated by a forked
    child (when this process may fork) is bit for bit one process's evaluation; the VM
    path is not split; a child that fails leaves its half to this process."""
    from ltdmodel.solvers import forked
    from ltdmodel.solvers import outputs as outputs_mod

    train, res = run
    names = ["veh1.v", "veh2.rear.f"] + train.coupling_force_names() + ["power_traction"]
    one = Selection(res.model, names, chunk=16, backend=backend).evaluate(res, workers=1)
    calls = []
    real = outputs_mod.in_forks

    def counted(tasks, workers):
        calls.append((len(tasks), workers, forked.can_fork()))
        return real(tasks, workers)

    monkeypatch.setattr(outputs_mod, "in_forks", counted)
    two = Selection(res.model, names, chunk=16, backend=backend).evaluate(res, workers=2)
    assert np.array_equal(one, two, equal_nan=True)
    assert calls[-1][:2] == ((2, 2) if backend == "numpy" else (1, 1))

    def child_fails(tasks, workers):
        done = real(tasks, workers)
        return done[:1] + [RuntimeError("worker process 1 failed")] * (len(done) - 1)

    monkeypatch.setattr(outputs_mod, "in_forks", child_fails)
    again = Selection(res.model, names, chunk=16, backend=backend).evaluate(res, workers=2)
    assert np.array_equal(one, again, equal_nan=True)


# ---- the numpy programs kept on disk (outputs.cached_program) ---------------------------


def test_a_program_saved_by_one_run_is_loaded_by_the_next_with_the_same_values(
        run, codegen_cache, monkeypatch):
    from ltdmodel.solvers import outputs
    from ltdmodel.solvers.vectorised import CODE_KEYS, Program

    train, res = run
    names = ["s_head", "veh1.v"] + train.coupling_force_names() + ["power_draft_gears"]
    reference = Selection(res.model, names, backend="VM").evaluate(res)
    f = res.model.selection_function(Selection(res.model, names).expressions)
    built = outputs.cached_program(f)  # nothing on disk yet: built, then saved
    path = outputs.program_path(f)
    assert path.parent == codegen_cache / "programs" and path.exists()
    monkeypatch.setattr(Program, "__init__", lambda self, f, cse=True: pytest.fail("built"))
    loaded = outputs.cached_program(f)
    assert all(np.array_equal(loaded.code[k], built.code[k]) for k in CODE_KEYS)
    assert [s[2:] for s in loaded.steps] == [s[2:] for s in built.steps]  # the same slots
    monkeypatch.setattr(outputs, "_PROGRAMS", outputs.OrderedDict())  # a fresh process
    sel = Selection(res.model, names, backend="numpy")
    assert np.array_equal(sel.evaluate(res), reference) and sel.backend == "numpy"


def test_an_unreadable_program_file_is_built_again(run, codegen_cache):
    from ltdmodel.solvers import outputs

    train, res = run
    f = res.model.selection_function(train.coupling_force_names())
    path = outputs.program_path(f)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not an npz")
    prog = outputs.cached_program(f)
    assert prog.supported and np.load(path)["op"].size == len(prog.steps)
    code = dict(np.load(path))
    code["o"] = code["o"].copy()
    k = int(np.flatnonzero(code["op"] == ca.OP_ADD)[0])
    code["o"][k, 0] = code["shape"][0]  # an addition's result past the work vector
    np.savez(path, **code)
    again = outputs.cached_program(f)
    assert np.array_equal(again.code["o"], prog.code["o"])  # built again, saved again
    assert np.array_equal(np.load(path)["o"], prog.code["o"])


def test_the_program_cache_off_writes_nothing_and_keeps_the_newest(run, codegen_cache,
                                                                 monkeypatch):
    from ltdmodel.solvers import outputs

    train, res = run
    monkeypatch.setattr(outputs, "_PROGRAMS", outputs.OrderedDict())
    monkeypatch.setenv("LTDMODEL_PROGRAM_CACHE", "0")
    Selection(res.model, ["cpl1.f"], backend="numpy").evaluate(res)
    assert not (codegen_cache / "programs").exists()
    monkeypatch.setattr(outputs, "OUTPUT_PROGRAM_ENTRIES", 2)
    paths = []
    for name in train.coupling_force_names():  # one program each, the oldest evicted
        f = res.model.selection_function([name])
        outputs.cached_program(f)
        paths.append(outputs.program_path(f))
    assert sorted((codegen_cache / "programs").iterdir()) == sorted(paths[-2:])


def test_peaks_chunk_by_chunk_are_numpys_argmax_of_the_whole_rows():
    from ltdmodel.components.train.outputs import Peaks

    rng = np.random.default_rng(3)
    A = np.round(rng.normal(size=(5, 40)), 1)  # ties within and across chunks
    A[1, [3, 30]] = 9.0  # the same largest value twice: the first time is the one
    A[2, 25], A[2, 35] = np.nan, np.inf  # a NaN counts as the largest, as in np.argmax
    A[3, 17:] = A[3].max() + 1.0  # a plateau starting inside a chunk
    A[4] = -np.abs(A[4])  # magnitudes: largest |value| of a negative row
    for magnitude in (False, True):
        whole = np.abs(A) if magnitude else A
        for cuts in ([0, 40], [0, 7, 17, 18, 30, 40], list(range(41))):
            peaks = Peaks(magnitude)
            for a, b in zip(cuts, cuts[1:]):
                peaks.add(a, A[:, a:b])
            np.testing.assert_array_equal(peaks.value, whole.max(axis=1))
            np.testing.assert_array_equal(peaks.index, np.argmax(whole, axis=1))
            # split in two and merged, as two processes give them
            first, later = Peaks(magnitude), Peaks(magnitude)
            first.add(0, A[:, :18])
            later.add(18, A[:, 18:])
            assert np.array_equal(first.merge(later).index, np.argmax(whole, axis=1))
        finite = np.where(np.isnan(whole), 0.0, whole)
        peaks = Peaks(magnitude)
        peaks.add(0, np.where(np.isnan(A), 0.0, A)[:, :9])
        peaks.add(9, np.where(np.isnan(A), 0.0, A)[:, 9:])
        assert peaks.argmax() == np.unravel_index(np.argmax(finite), finite.shape)


class _ReductionWithPid:
    """A summary's Reduction that says which process made it (a top-level class: a
    forked child sends it back pickled)."""

    def __init__(self, *args):
        from ltdmodel.components.train.outputs import Reduction

        self.inner = Reduction(*args)
        self.pids = {os.getpid()}

    def add(self, a, b, Y):
        self.inner.add(a, b, Y)

    def merge(self, later):
        self.inner.merge(later.inner)
        self.pids |= later.pids
        return self


def test_a_reduction_in_two_processes_is_the_one_in_one(run):
    train, res = run
    names = train.coupling_force_names() + ["power_traction", "veh1.v"]
    peaks = {"peak": (names, False), "magnitude": (names, True)}
    Y = Selection(res.model, names, backend="VM").evaluate(res)
    # the later half merged by concatenation, or in place (room up to the run's end)
    for workers, stop in ((1, None), (2, None), (2, res.t.size)):
        sel = Selection(res.model, names, chunk=17, backend="numpy")
        got = sel.reduce(res, lambda a, b, stop=stop: _ReductionWithPid(
            names, names[:2], peaks, a, b, stop), workers=workers)
        # two: the second half by a forked child, when this process may fork (pytest's may
        # hold other threads: then both halves are reduced here and merged the same way)
        assert len(got.pids) == (workers if can_fork() else 1)
        r = got.inner
        assert np.array_equal(r.kept, Y[:2]) and list(r.rows) == names[:2]
        np.testing.assert_array_equal(r.peaks["peak"].value, Y.max(axis=1))
        np.testing.assert_array_equal(r.peaks["peak"].index, Y.argmax(axis=1))
        np.testing.assert_array_equal(r.peaks["magnitude"].value, np.abs(Y).max(axis=1))
        assert r.peaks["peak"].argmax() == np.unravel_index(np.argmax(Y), Y.shape)
