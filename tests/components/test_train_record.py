"""The run path's side of the whole-model cache (components.train.record): a warm run
loads the train's record and compiled model instead of building them, and gives the run
of a fresh build; another input misses; the off switch builds every time."""

import numpy as np
import pytest
from ltdmodel.components.train.outputs import brake_timing
from ltdmodel.components.train.record import TrainRecord, built

import ltdmodel as ltd
from ltdmodel.codegen import model_cache

T = np.linspace(0.0, 3.0, 301)
SELF_LOCKING = ("h1 + h2 < tan(theta) does not hold with h1 = 0.5, h2 = 0.03, theta = "
                "0.405964 rad (0.53 is not < 0.429841)")


@pytest.fixture
def builds(codegen_cache, small_braked_train):
    """``build(v0)``: the small braked train (counted in ``build.trains``)."""
    def build(v0=10.0):
        build.trains.append(small_braked_train(v0=v0, t_brake=0.5))
        return build.trains[-1]
    build.trains = []
    return build


def test_a_warm_run_loads_the_build_and_runs_as_a_fresh_one(builds):
    record, model, _ = built(("small", 10.0), builds)
    warm, restored, _ = built(("small", 10.0), builds)
    assert len(builds.trains) == 1  # the second build came from the cache
    assert warm == record == TrainRecord.of(builds.trains[0])
    assert warm.coupling_force_names() == builds.trains[0].coupling_force_names()
    assert warm.describe() == builds.trains[0].describe()
    a = ltd.simulate(model, T, progress=False)
    b = ltd.simulate(restored, T, progress=False)
    assert np.array_equal(a.x, b.x)
    names = warm.coupling_force_names() + ["s_head", "veh1.v"]
    assert np.array_equal(a.evaluate(names), b.evaluate(names))
    assert brake_timing(warm, b) == brake_timing(builds.trains[0], a)
    # the constraints of the gears, checked as on the fresh model
    errors = []
    for m in (model, restored):
        with pytest.raises(ltd.ConstraintError) as err:
            m.parameter_vector({"h1": 0.5})
        errors.append((str(err.value), err.value.parameters))
    text, parameters = errors[0]
    assert text.startswith(f"model 'train': WedgeSpringGear 'train.cpl1': {SELF_LOCKING}: ")
    assert text.endswith("(the same constraint fails in 1 other component)")
    assert parameters == ["h1", "h2", "theta"] and errors[1] == errors[0]


def test_another_input_misses_and_the_off_switch_always_builds(builds, monkeypatch,
                                                                codegen_cache):
    built(("small", 10.0), builds)
    _, model, _ = built(("small", 12.0), lambda: builds(12.0))
    assert len(builds.trains) == 2
    assert model.state_start[model.state_names.index("veh1.v")] == 12.0
    monkeypatch.setenv("LTDMODEL_MODEL_CACHE", "0")
    saves = model_cache.stats["saves"]
    built(("small", 10.0), builds)
    built(("small", 14.0), lambda: builds(14.0))
    assert len(builds.trains) == 4 and model_cache.stats["saves"] == saves
    assert len(list((codegen_cache / "models").glob("*.pkl"))) == 2


def test_a_record_has_no_symbols_to_give():
    """The run path gets a record, not a Train: what needs the train's symbols
    (sensitivities, optimisation, an equilibrium start) cannot take it by mistake."""
    record = TrainRecord("t", ("locomotive", "wagon"), (None, 1), (), (), None, (),
                         "calibrated", 40.0, "")
    for name in ("P", "equilibrium_start", "walk", "simulate"):
        assert not hasattr(record, name)
    with pytest.raises(AttributeError):
        record.kinds = ()  # frozen: plain data
