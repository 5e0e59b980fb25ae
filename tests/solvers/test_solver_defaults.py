"""A system's solver_defaults (ltdmodel.modelling.component.Component.solver_defaults): the
compiled model integrates with them unless the caller gives its own options, they survive
the whole-model cache, and the pneumatic brake's train declares its BDF order."""

import numpy as np
from ltdmodel.components.brakes.pneumatic.system import SOLVER_DEFAULTS

import ltdmodel as ltd
from ltdmodel.codegen import library, model_cache

T = np.linspace(0.0, 0.2, 201)  # s: about 4.5 periods of the two-mass spring


def steps(res):
    return int(res.stats["nsteps"])


def test_a_systems_solver_defaults_reach_idas_and_a_callers_options_win(two_masses):
    plain = ltd.compile(two_masses())
    sys_ = two_masses()
    sys_.solver_defaults = {"max_multistep_order": 1}  # backward Euler
    euler = ltd.compile(sys_)
    assert plain.solver_defaults == {} and euler.solver_defaults == {"max_multistep_order": 1}
    a, b = ltd.simulate(plain, T), ltd.simulate(euler, T)
    assert b.options["max_multistep_order"] == 1 and "max_multistep_order" not in a.options
    # first order needs many more steps for the same tolerance on an undamped oscillator
    assert steps(b) > 5 * steps(a)
    c = ltd.simulate(euler, T, max_multistep_order=5)  # the caller's option wins
    assert steps(c) == steps(ltd.simulate(plain, T, max_multistep_order=5))
    assert np.array_equal(c.x, ltd.simulate(plain, T, max_multistep_order=5).x)


def test_the_solver_defaults_survive_the_model_cache(codegen_cache, two_masses):
    sys_ = two_masses()
    sys_.solver_defaults = {"max_multistep_order": 2}
    model = ltd.compile(sys_)
    f, why = library.grouped_dae_function(model)
    assert f is not None, why
    k = model_cache.key(("two-mass, order 2", 1))
    model_cache.save(k, model)
    restored, _ = model_cache.load(k)
    assert restored.solver_defaults == {"max_multistep_order": 2}
    a, b = ltd.simulate(model, T), ltd.simulate(restored, T)
    assert steps(a) == steps(b) and np.array_equal(a.x, b.x)


def test_a_pneumatic_train_integrates_at_bdf_order_two_a_calibrated_one_at_idas_default():
    from ltdmodel.components.train.train import Train

    assert dict(SOLVER_DEFAULTS) == {"max_multistep_order": 2}
    types = ["HXD1", "C80", "C80"]
    pn = ltd.compile(Train("t", types, brake="pneumatic", v0=10.0))
    cal = ltd.compile(Train("t", types, v0=10.0))
    assert pn.solver_defaults == {"max_multistep_order": 2} and cal.solver_defaults == {}
    res = ltd.simulate(pn, np.linspace(0.0, 1.0, 11))
    assert res.options["max_multistep_order"] == 2
