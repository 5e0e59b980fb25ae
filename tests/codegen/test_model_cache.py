"""The whole-model cache (ltdmodel.codegen.model_cache): a restored model runs as the one
it was saved from, its key follows every source file and input, and a bad file is
removed with a warning and built again."""

import json
import shutil
import time
import types

import numpy as np
import pytest

import ltdmodel as ltd
from ltdmodel.codegen import library, model_cache
from ltdmodel.errors import ModelError

T = np.linspace(0.0, 0.05, 501)


@pytest.fixture
def saved(codegen_cache, two_masses):
    """A compiled two-mass model, its library built, saved under a key of its own."""
    model = ltd.compile(two_masses())
    f, why = library.grouped_dae_function(model)
    assert f is not None, why
    k = model_cache.key(("two-mass", 1))
    model_cache.save(k, model, {"note": "extra"})
    return model, k, codegen_cache / "models"


def test_a_restored_model_runs_bit_identical_to_the_one_saved(saved):
    model, k, _ = saved
    restored, extra = model_cache.load(k)
    assert extra == {"note": "extra"}
    assert (restored.nx, restored.nz, restored.np) == (model.nx, model.nz, model.np)
    a = ltd.simulate(model, T, params={"spring.c": 2e6})
    b = ltd.simulate(restored, T, params={"spring.c": 2e6})
    assert b.stats["backend"] == "C grouped"
    assert np.array_equal(a.x, b.x)
    assert np.array_equal(a["spring.f"], b["spring.f"])  # observables: from the .sx file
    # the bounds' messages are the saved model's
    for m in (model, restored):
        with pytest.raises(ModelError) as err:
            m.parameter_vector({"spring.c": -1.0})
        assert str(err.value) == ("model 'sim': parameter 'c' = -1.0 N/m must be positive "
                                  "(stiffness)")


def test_the_key_follows_the_inputs_and_every_source_and_data_file(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "data").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "data" / "wagon.toml").write_text("mass_t = 93\n")
    module = types.SimpleNamespace(__file__=str(pkg / "__init__.py"))
    k = model_cache.key(("a", 1), (module,))
    assert model_cache.key(("a", 1), (module,)) == k
    assert model_cache.key(("a", 2), (module,)) != k
    keys = {k}
    for path, text in (("data/wagon.toml", "mass_t = 94\n"), ("__init__.py", "x = 1\n"),
                       ("new.py", "")):
        (pkg / path).write_text(text)
        model_cache.tree_digest.cache_clear()  # a new process: sources hashed again
        keys.add(model_cache.key(("a", 1), (module,)))
    assert len(keys) == 4
    (pkg / "notes.txt").write_text("not a source")
    model_cache.tree_digest.cache_clear()
    assert model_cache.key(("a", 1), (module,)) in keys


def test_a_corrupt_or_truncated_file_is_removed_with_a_warning(saved):
    _, k, folder = saved
    pkl, sx = folder / f"{k}.pkl", folder / f"{k}.sx"
    sx.write_bytes(sx.read_bytes()[:-10])
    with pytest.warns(RuntimeWarning, match=rf"model cache: cannot read {pkl} \(ValueError: "
                      rf"{k}.sx is missing or of the wrong size\); removed, the model is "
                      "built again"):
        assert model_cache.load(k) is None
    assert not pkl.exists() and not sx.exists()
    assert model_cache.load(k) is None  # no entry: a plain miss


def test_a_corrupt_pickle_is_removed_with_a_warning(saved):
    _, k, folder = saved
    (folder / f"{k}.pkl").write_bytes(b"not a pickle")
    with pytest.warns(RuntimeWarning, match="model cache: cannot read .* removed, the model "
                      "is built again"):
        assert model_cache.load(k) is None


def test_a_corrupt_symbolic_file_is_rebuilt_when_first_needed(saved, two_masses):
    model, k, folder = saved
    sx = folder / f"{k}.sx"
    sx.write_bytes(b"x" * sx.stat().st_size)  # the right size, unreadable
    restored, _ = model_cache.load(k)
    with pytest.raises(ModelError, match=rf"model cache: cannot read {sx} \(Deserializing"
                       r"Stream sanity check failed.*\); delete it \(or set "
                       r"LTDMODEL_MODEL_CACHE=0\) and run again"):
        restored.observables  # noqa: B018 - reading it is the test
    sx.write_bytes(b"x" * sx.stat().st_size)
    restored, _ = model_cache.load(k, rebuild=lambda: ltd.compile(two_masses()))
    a = ltd.simulate(restored, T)
    with pytest.warns(RuntimeWarning, match=f"model cache: cannot read {sx}"):
        f = a["spring.f"]
    assert np.array_equal(f, ltd.simulate(model, T)["spring.f"])


def test_a_removed_library_is_a_miss(saved):
    model, k, _ = saved
    library.library_path(library.grouped_key(model)).unlink()
    assert model_cache.load(k) is None


def test_the_kernels_probe_is_kept_on_disk_and_probed_again_if_unreadable(codegen_cache,
                                                                          monkeypatch):
    """vector_flags() compiles two test kernels once per machine and compiler, not once per
    process: a run that loads its model from the cache does not pay for them."""
    from ltdmodel.codegen import kernels

    monkeypatch.setattr(kernels, "_PROBED", {})
    flags = kernels.vector_flags()
    (record,) = codegen_cache.glob("probe_*.json")
    monkeypatch.setattr(kernels, "_PROBED", {})  # a new process

    def no_compiler(*args, **kw):
        raise AssertionError("the probe ran again")

    monkeypatch.setattr(kernels.subprocess, "run", no_compiler)
    assert kernels.vector_flags() == flags
    monkeypatch.undo()
    monkeypatch.setenv("LTDMODEL_CACHE", str(codegen_cache))
    monkeypatch.setattr(kernels, "_PROBED", {})
    record.write_text("{not json")
    assert kernels.vector_flags() == flags  # probed again and kept
    assert [list(v) for v in flags] == json.loads(record.read_text())


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")
def test_on_a_cold_cache_the_probe_runs_beside_the_build(codegen_cache, monkeypatch):
    """prefetch_vector_flags() starts the probe in a thread when its record is missing;
    vector_flags() then waits for it and has its result, the probe's as run directly;
    with the record on disk it starts nothing."""
    from ltdmodel.codegen import kernels

    monkeypatch.setattr(kernels, "_PROBED", {})
    direct = kernels.vector_flags()
    (record,) = codegen_cache.glob("probe_*.json")
    record.unlink()
    monkeypatch.setattr(kernels, "_PROBED", {})
    monkeypatch.setattr(kernels, "_PREFETCH", {})
    kernels.prefetch_vector_flags()
    thread = kernels._PREFETCH["gcc"]
    assert thread.name == "ltdmodel-probe"
    assert kernels.vector_flags() == direct and not thread.is_alive()
    assert record.exists()
    monkeypatch.setattr(kernels, "_PROBED", {})
    monkeypatch.setattr(kernels, "_PREFETCH", {})
    kernels.prefetch_vector_flags()
    assert kernels._PREFETCH == {}  # known: nothing started


def test_only_the_most_recently_used_entries_are_kept(saved, monkeypatch):
    model, k, folder = saved
    monkeypatch.setattr(model_cache, "MODEL_CACHE_ENTRIES", 2)
    time.sleep(0.02)
    model_cache.save("second", model)
    time.sleep(0.02)
    assert model_cache.load(k) is not None  # a hit: now the most recent
    time.sleep(0.02)
    model_cache.save("third", model)
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        f"{name}.{ext}" for name in (k, "third") for ext in ("pkl", "sx"))


def test_a_restored_model_names_what_it_cannot_build(saved):
    """Only the simulation's library is kept: another layout of the compiled code (or a
    sensitivity library) needs the grouping pass, which needs the Train."""
    _, k, _ = saved
    restored, _ = model_cache.load(k)
    with pytest.raises(ModelError) as err:
        ltd.simulate(restored, T, codegen={"kernels": False})
    assert str(err.value) == (
        "model 'sim' was loaded from the model cache, which keeps its compiled simulation "
        "library only: for other codegen options or compiled sensitivities, build it from "
        "its Train (or run with LTDMODEL_MODEL_CACHE=0)")
    assert ltd.simulate(restored, T, codegen=False).stats["backend"] == "SX VM"


def test_the_switch_is_the_config_default_unless_the_environment_says(monkeypatch):
    from ltdmodel import config

    monkeypatch.delenv("LTDMODEL_MODEL_CACHE", raising=False)
    assert config.model_cache_enabled() is True
    monkeypatch.setattr(config, "MODEL_CACHE", False)
    assert config.model_cache_enabled() is False
    monkeypatch.setenv("LTDMODEL_MODEL_CACHE", "1")
    assert config.model_cache_enabled() is True
    monkeypatch.setenv("LTDMODEL_MODEL_CACHE", "0")
    monkeypatch.setattr(config, "MODEL_CACHE", True)
    assert config.model_cache_enabled() is False
