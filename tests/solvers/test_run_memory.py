"""The memory of one run (issues 22/23): ``simulate(keep_integrator=False)`` frees the
integrator (CasADi's dense output pattern, as large as the trajectory) when the run ends,
with the same trajectory bit for bit; ``run_consist`` (``ltd simulate``) runs so."""

import numpy as np

import ltdmodel as ltd
from ltdmodel.solvers import simulate as sim

TOL = {"reltol": 1e-4, "abstol": 1e-5}


def idas_entries(model):
    return [k for k in model._cache if isinstance(k, tuple) and k[0] == "idas"]


def test_a_run_that_keeps_no_integrator_has_the_same_trajectory_bit_for_bit(
        small_braked_train):
    model = ltd.compile(small_braked_train())
    t = np.linspace(0.0, 3.0, 301)
    lone = ltd.simulate(model, t, keep_integrator=False, **TOL)
    assert idas_entries(model) == []  # built for the run, freed with it
    kept = ltd.simulate(model, t, **TOL)
    assert len(idas_entries(model)) == 1
    np.testing.assert_array_equal(lone.x, kept.x)
    np.testing.assert_array_equal(lone.z, kept.z)
    assert lone.stats["nsteps"] == kept.stats["nsteps"]
    again = ltd.simulate(model, t, keep_integrator=False, **TOL)  # takes the cached one
    assert again.build_time < lone.build_time and len(idas_entries(model)) == 1
    np.testing.assert_array_equal(again.x, kept.x)


def test_a_lone_integrator_is_the_cached_one_when_there_is_one(small_braked_train):
    model = ltd.compile(small_braked_train())
    t = np.linspace(0.0, 1.0, 11)
    lone = sim.integrator(model, t, cache=False, **TOL)
    assert idas_entries(model) == [] and lone.size_out("xf") == (model.nx, 11)
    cached = sim.integrator(model, t, **TOL)
    assert sim.integrator(model, t, cache=False, **TOL) is cached


def test_run_consist_frees_its_integrator_before_the_outputs(tmp_path, monkeypatch):
    """ltd simulate's run: no integrator is left in the model's cache once the Result
    exists (the summary, the CSV and the figures run without its pattern)."""
    from ltdmodel.components.train import run as run_mod

    seen = {}
    summarise = run_mod.summarise

    def spy(train, res):
        seen["idas"] = idas_entries(res.model)
        return summarise(train, res)

    monkeypatch.setattr(run_mod, "summarise", spy)
    path = tmp_path / "c.toml"
    path.write_text('name = "c"\ninitial_speed_kmh = 36.0\n[[vehicles]]\ntype = "HXD1"\n'
                    '[[vehicles]]\ntype = "C80"\n')
    _, res, summary = run_mod.run_consist(path, t_end=2.0)
    assert seen["idas"] == [] and summary["distance_m"] > 19.0
