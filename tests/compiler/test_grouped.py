"""The grouped model (ltdmodel.compiler.grouping): one template per component structure, mapped
over its instances, is the same DAE as the flat one, and it is what runs by default."""

import logging
import shutil

import casadi as ca
import numpy as np
import pytest
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.track import Track
from ltdmodel.studies import shunting_impact
from ltdmodel.studies.full_braking import build_train

import ltdmodel as ltd
from ltdmodel.codegen import library as codegen
from ltdmodel.solvers.simulate import integrator

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")


def flat_and_grouped(model, xs, z, p, t):
    """(residual, Jacobian d res / d [xs; z]) of the scaled flat SX DAE and of the grouped
    kernels (the functions codegen generates), at one point."""
    d = model.dae()
    X, R = ca.vertcat(d["x"], d["z"]), ca.vertcat(d["ode"], d["alg"])
    flat = ca.Function("flat", [d["t"], d["x"], d["z"], d["p"]], [R, ca.jacobian(R, X)])
    r_flat, j_flat = (v.full() for v in flat(t, xs, z, p))
    _, daeF, jacF = codegen._grouped_functions(model)
    r_grp = np.concatenate([v.full() for v in daeF(t, xs, z, p, [])])
    jo_x, ja_x, jo_z, ja_z = (v.full() for v in jacF(t, xs, z, p, []))
    j_grp = np.block([[jo_x, jo_z], [ja_x, ja_z]])
    return r_flat.ravel(), j_flat, r_grp.ravel(), j_grp


def perturbed_point(model, seed=0):
    rng = np.random.default_rng(seed)
    xs = model.state_start / model.state_nominal + 0.3 * rng.standard_normal(model.nx)
    z = model.alg_start + 0.1 * rng.standard_normal(model.nz)
    return xs, z


def small_train(**kw):
    track = Track([0.0, 500.0, 510.0, 2000.0], [0.0, 0.0, -10.0, -10.0],
                  curve_distance=[0.0, 100.0], radius=[0.0, 600.0], width=2.0)
    return Train.from_types(["HXD1", "C80", "C80", "HXD1", "C80", "TAIL"], v0=10.0,
                            track=track, params={"reduction": 170e3}, **kw)


@pytest.mark.parametrize("build", [
    lambda: shunting_impact.build("wedge"),
    lambda: shunting_impact.build("lookup"),
    small_train,
    lambda: small_train(gear="lookup"),
    # box tables: the locomotives' gears have other tables than the wagons' (other corners
    # and values), so they must not share a template or must lift the values exactly
    lambda: small_train(gear_options={"tables": "box"}),
    # the pneumatic brake: pipe segments, valves and volumes on three levels of templates
    lambda: build_train("wedge", 4, brake="pneumatic"),
], ids=["shunting-wedge", "shunting-lookup", "train-brakes-track-locomotives", "train-lookup",
        "train-box-tables", "train-pneumatic"])
def test_grouped_residual_and_jacobian_equal_the_flat_ones(build):
    model = ltd.compile(build())
    p = model.parameter_vector()
    for seed, t in ((0, 0.0), (1, 3.7), (2, 25.0)):
        xs, z = perturbed_point(model, seed)
        r_flat, j_flat, r_grp, j_grp = flat_and_grouped(model, xs, z, p, t)
        assert np.all(np.isfinite(r_flat))
        np.testing.assert_allclose(r_grp, r_flat, rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(r_flat)))
        np.testing.assert_allclose(j_grp, j_flat, rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(j_flat)))
        # the same sparsity too: no entry the flat Jacobian has is missing
        assert np.array_equal(j_grp != 0, j_flat != 0)


def test_the_consist_file_train_is_a_few_templates_and_the_same_dae():
    """The 1+1 consist (212 vehicles): every C80's brake cylinder, coupling and body share
    one template each although their brake-pipe positions differ (those constants are
    lifted into per-instance inputs); residual and Jacobian equal the flat ones."""
    model = ltd.compile(build_train())
    g = model.grouped
    sizes = sorted((grp.n for grp in g.groups), reverse=True)
    assert len(g.groups) <= 15
    assert sizes[:3] == [210, 210, 208]  # cylinders, bodies, wagon-wagon couplings
    assert sum(sizes) == len({o for grp in g.groups for o in grp.owners})
    assert g.constants.size >= 210  # at least one position per cylinder
    p = model.parameter_vector({"gap": 0.02, "cpl12.k": 6e8})
    xs, z = perturbed_point(model)
    r_flat, j_flat, r_grp, j_grp = flat_and_grouped(model, xs, z, p, 20.0)
    np.testing.assert_allclose(r_grp, r_flat, rtol=1e-12, atol=1e-12 * np.max(np.abs(r_flat)))
    np.testing.assert_allclose(j_grp, j_flat, rtol=1e-12, atol=1e-12 * np.max(np.abs(j_flat)))


T = np.linspace(0.0, 5.0, 51)
#: tight, so that the two paths' different rounding (1e-16) stays far below the comparison
TOL = {"reltol": 1e-8, "abstol": 1e-8}


@needs_gcc
def test_compiled_by_default_and_per_instance_and_shared_parameters_need_no_rebuild(
        codegen_cache, monkeypatch, caplog):
    monkeypatch.delenv("LTDMODEL_CODEGEN", raising=False)
    model = ltd.compile(small_train())
    before = dict(codegen.stats)
    with caplog.at_level(logging.INFO, logger="ltdmodel"):
        res = ltd.simulate(model, T, progress=False, **TOL)
    assert res.stats["backend"] == "C grouped"
    assert "compiled" in res.stats["backend_reason"]
    assert any("compiled C, grouped layout" in r.getMessage() for r in caplog.records)
    for params in ({"cpl2.k": 6e8}, {"gap": 0.03}):
        a = ltd.simulate(model, T, params, progress=False, **TOL)
        b = ltd.simulate(model, T, params, progress=False, codegen=False, **TOL)
        assert a.stats["backend"] == "C grouped" and b.stats["backend"] == "SX VM"
        # the compiled library evaluates the VM's trajectory with these parameters exactly
        daeF = integrator(model, T, **TOL).get_function("daeF")
        assert daeF.class_name() == "External"
        flat = ca.Function("flat", [model.dae()[k] for k in ("t", "x", "z", "p")],
                           [model.dae()["ode"]])
        pv = model.parameter_vector(params)
        for k in range(0, T.size, 10):
            xs = b.x[:, k] / model.state_nominal
            r_c = daeF(T[k], xs, b.z[:, k], pv, [])[0].full()
            r_f = flat(T[k], xs, b.z[:, k], pv).full()
            np.testing.assert_allclose(r_c, r_f, rtol=1e-12, atol=1e-12 * np.abs(r_f).max())
        # and its trajectory is the VM's within the stick-slip's sensitivity to rounding
        scale = np.max(np.abs(b.x), axis=1, keepdims=True) + 1e-9  # per state, its range
        assert np.max(np.abs(a.x - b.x) / scale) < 1e-3
        assert not np.allclose(a.x, res.x, rtol=1e-6, atol=1e-6)  # the parameter acted
    assert codegen.stats["compiles"] == before["compiles"] + 1


def test_environment_forces_the_virtual_machine(codegen_cache, monkeypatch):
    monkeypatch.setenv("LTDMODEL_CODEGEN", "0")
    res = ltd.simulate(ltd.compile(shunting_impact.build("wedge")), np.linspace(0, 0.1, 11),
                       progress=False)
    assert res.stats["backend"] == "SX VM"
    assert res.stats["backend_reason"] == "LTDMODEL_CODEGEN=0 forces the virtual machine"
    assert not list(codegen_cache.glob("ltd_*.so"))


@needs_gcc
@pytest.mark.parametrize("option, reason", [
    ({"compiler": "no-such-cc"}, "no C compiler 'no-such-cc' found"),
    ({"flags": ("-no-such-flag",)}, "gcc failed (exit 1)"),
])
def test_a_failed_compilation_falls_back_loudly(codegen_cache, caplog, option, reason):
    model = ltd.compile(shunting_impact.build("wedge"))
    t = np.linspace(0, 0.1, 11)
    with caplog.at_level(logging.WARNING, logger="ltdmodel"):
        res = ltd.simulate(model, t, progress=False, codegen=option)
    assert res.stats["backend"] == "SX VM"
    assert res.stats["backend_reason"].startswith(reason)
    warn = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert warn and reason in warn[0].getMessage()
    ref = ltd.simulate(model, t, progress=False, codegen=False)
    np.testing.assert_array_equal(res.x, ref.x)
