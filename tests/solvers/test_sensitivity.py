"""Sensitivities through IDAS against central finite differences and analytic results."""

import numpy as np
import pytest

import ltdmodel as ltd
from ltdmodel.modelling.translational import Damper, Mass, Spring, SpringDamper
from ltdmodel.solvers.sensitivity import Final, Maximum, Quadrature, SmoothMax, sensitivities

TIGHT = {"reltol": 1e-10, "abstol": 1e-12}


def damped_chain(n=5):
    """:func:`damped_chain_system`, compiled."""
    return ltd.compile(damped_chain_system(n))


def damped_chain_system(n=5):
    """n masses, spring-dampers between them, and a Maxwell element (spring and damper
    in series) between the last two: its inner node velocity is an algebraic variable,
    so the DAE is index 1 with nz > 0."""
    sys = ltd.System("chain")
    ms = [sys.add(Mass(f"m{i}", m=1000.0 * (1 + 0.2 * i), v0=1.0 if i == 0 else 0.0))
          for i in range(n)]
    for i in range(n - 2):
        e = sys.add(SpringDamper(f"e{i}", c=1e6 * (1 + 0.1 * i), d=5e3))
        sys.connect(ms[i].flange_b, e.flange_a)
        sys.connect(e.flange_b, ms[i + 1].flange_a)
    sp = sys.add(Spring("mx_spring", c=2e6))
    da = sys.add(Damper("mx_damper", d=2e4))
    sys.connect(ms[n - 2].flange_b, sp.flange_a)
    sys.connect(sp.flange_b, da.flange_a)
    sys.connect(da.flange_b, ms[n - 1].flange_a)
    return sys


def central_differences(model, t, outputs, params, rel=1e-4):
    """d y / d p by central differences of the output values (same quadratures)."""
    p0 = model.parameter_vector()
    cols = []
    for name in params:
        h = rel * abs(p0[model.parameter_index(name)])
        ys = []
        for sign in (1, -1):
            values = {name: p0[model.parameter_index(name)] + sign * h}
            r = sensitivities(model, t, outputs, params[:1], values=values,
                              method="forward", **TIGHT)
            ys.append(r.values)
        cols.append((ys[0] - ys[1]) / (2 * h))
    return np.array(cols).T


def assert_close(J, FD, rtol=1e-3):
    # relative to each entry, with a floor at 1e-2 of the row's largest derivative: for
    # entries a million times below it (a tail damper on the peak force) the central
    # differences carry the adaptive step sequence's noise, ~1e-5 of the row's largest
    floor = 1e-2 * np.max(np.abs(FD), axis=1, keepdims=True)
    err = np.abs(J - FD) / (np.abs(FD) + floor)
    assert np.max(err) <= rtol, f"max relative error {np.max(err):.2e}\nJ={J}\nFD={FD}"


def power(name_f, name_v):
    return lambda m: m.expression(name_f) * m.expression(name_v)


@pytest.mark.parametrize("method", ["forward", "adjoint"])
def test_two_masses_against_finite_differences(method, two_masses):
    model = ltd.compile(two_masses())
    T = np.pi * np.sqrt(1000.0 / (2 * 1e6))
    t = np.linspace(0, 0.8 * T, 101)
    outputs = [
        Final("m2.v"), Final("spring.f", scale=1e4),
        # the spring pushes m2 with -f (f is positive in tension)
        Quadrature(lambda m: -m.expression("spring.f") * m.expression("m2.v"),
                   label="work_on_m2", scale=100.0),
        Quadrature("spring.s_rel"),
        SmoothMax("spring.f", 50, absolute=True, scale=2e4, reference=2e4),
    ]
    params = ["spring.c", "m1.m", "m2.m"]
    res = sensitivities(model, t, outputs, params, method=method, **TIGHT)
    assert res.method == method
    assert_close(res.jacobian, central_differences(model, t, outputs, params))
    # the work done on m2 is its kinetic energy at the end
    v2 = res.value("final(m2.v)")
    assert res.value("work_on_m2") == pytest.approx(0.5 * 1000.0 * v2 ** 2, rel=1e-7)


@pytest.mark.parametrize("method", ["forward", "adjoint"])
def test_damped_chain_with_algebraic_variable(method):
    model = damped_chain()
    assert model.nz >= 1  # the Maxwell element's inner node
    t = np.linspace(0, 0.15, 151)
    outputs = [
        Final("m4.v"), Final("mx_damper.f", scale=1e3),
        # nonlinear in the states: the adjoint needs x(tf) for its seed (one more run)
        Final(lambda m: m.expression("m4.v") ** 2 * m.expression("mx_spring.s_rel"),
              label="nonlinear", scale=1e-4),
        Quadrature(power("mx_damper.f", "mx_damper.v_rel"), label="dissipated", scale=10.0),
        SmoothMax(["e0.f", "e1.f", "e2.f", "mx_spring.f"], 100, absolute=True,
                  scale=2e4, reference=2e4),
    ]
    params = ["e0.c", "e1.d", "mx_spring.c", "mx_damper.d", "m2.m"]
    res = sensitivities(model, t, outputs, params, method=method, **TIGHT)
    assert_close(res.jacobian, central_differences(model, t, outputs, params))


def test_forward_and_adjoint_agree_and_auto_picks():
    model = damped_chain()
    t = np.linspace(0, 0.1, 51)
    out = [SmoothMax(["e0.f", "e1.f"], 80, absolute=True, scale=2e4, reference=2e4)]
    params = ["e0.c", "e0.d", "e1.c", "m1.m"]
    a = sensitivities(model, t, out, params, **TIGHT)
    assert a.method == "adjoint"  # 4 parameters, 1 output
    f = sensitivities(model, t, out, params, method="forward", **TIGHT)
    np.testing.assert_allclose(a.jacobian, f.jacobian, rtol=1e-5)
    assert sensitivities(model, t, out + [Final("m1.v")], params[:2], **TIGHT
                         ).method == "forward"


def ks_expected(sharpness):
    """Laplace's method on |f| = M sin(w t) over [0, pi/w], n = 2 signals (+-f):
    M - KS ~ ln(n T / tau_eff) / rho, with n T / tau_eff = sqrt(2 pi sharpness); and
    d ln KS / d ln c, d ln KS / d ln m1 from d ln M, d ln(sqrt of the curvature)."""
    gap = np.log(np.sqrt(2 * np.pi * sharpness)) / sharpness
    d_c = (0.5 - 0.75 / sharpness) / (1 - gap)
    d_m1 = 0.5 * (0.5 + 0.25 / sharpness) / (1 - gap)
    return gap, d_c, d_m1


@pytest.mark.parametrize("method", ["forward", "adjoint"])
def test_two_mass_peak_force_analytic(method, two_masses):
    # peak force v0 sqrt(c m / 2): d ln F / d ln c = 1/2, d ln F / d ln m = 1/2
    m, c, v0 = 1000.0, 1e6, 1.0
    model = ltd.compile(two_masses(m, c, v0))
    M = v0 * np.sqrt(c * m / 2)
    t = np.linspace(0, np.pi * np.sqrt(m / (2 * c)), 201)
    sh = 1000.0
    out = SmoothMax("spring.f", sh, absolute=True, scale=M)
    res = sensitivities(model, t, out, ["spring.c", "m1.m", "m2.m"], method=method,
                        normalised=True, **TIGHT)
    d = res.gradient(out.label)
    assert d["spring.c"] == pytest.approx(0.5, abs=5e-3)  # O(ln(sharpness) / sharpness)
    assert d["m1.m"] + d["m2.m"] == pytest.approx(0.5, abs=5e-3)
    # and the finite-sharpness corrections are the predicted ones
    gap, d_c, d_m1 = ks_expected(sh)
    assert res.value(out.label) == pytest.approx(M * (1 - gap), rel=2e-5)
    assert d["spring.c"] == pytest.approx(d_c, abs=2e-5)
    assert d["m1.m"] == pytest.approx(d_m1, abs=2e-5)


def test_smooth_max_within_its_bound(two_masses):
    # documented: M - (1/rho)(1/2 + ln(n T sqrt(rho a) / 2)) <= KS <= M
    model = ltd.compile(two_masses())
    T = np.pi * np.sqrt(1000.0 / (2 * 1e6))
    t = np.linspace(0, 1.3 * T, 2601)  # a second, partial hump of |f| too
    res = ltd.simulate(model, t, **TIGHT)
    f = np.abs(res["spring.f"])
    k = int(np.argmax(f))
    M = f[k]
    dt = t[1] - t[0]
    a = abs(f[k + 1] - 2 * f[k] + f[k - 1]) / dt ** 2  # curvature at the peak
    for sh in (5.0, 30.0, 300.0):
        out = SmoothMax("spring.f", sh, absolute=True)
        r = sensitivities(model, t, out, ["spring.c"], **TIGHT)
        c, rho = r.references[out.label]
        assert c == pytest.approx(M, rel=1e-9)  # reference = max of the simulation
        ks = r.value(out.label)
        lower = M - (0.5 + np.log(2 * (t[-1] - t[0]) * np.sqrt(rho * a) / 2)) / rho
        assert lower <= ks <= M * (1 + 1e-9), (sh, lower, ks, M)


def test_no_rebuild_between_parameter_values():
    model = damped_chain()
    t = np.linspace(0, 0.1, 51)
    out = [Final("m4.v"), SmoothMax(["e0.f", "e1.f"], 50, scale=2e4)]
    r1 = sensitivities(model, t, out, ["e0.c", "m1.m", "e1.d"], method="adjoint")
    builds = model.builds
    r2 = sensitivities(model, t, out, ["e0.c", "m1.m", "e1.d"], method="adjoint",
                       values={"e0.c": 2e6, "m1.m": 900.0})
    assert model.builds == builds  # the integrator and the signal function were reused
    assert r2.build_time < 0.05 * max(r1.build_time, 1e-3) + 1e-3
    assert not np.allclose(r1.values, r2.values)


def test_errors_name_the_culprit(two_masses):
    model = ltd.compile(two_masses())
    t = [0.0, 0.01]
    with pytest.raises(ltd.ModelError, match=r"no parameter 'spring.k'.*did you mean 'spring.c'"):
        sensitivities(model, t, "m2.v", ["spring.k"])
    with pytest.raises(ltd.ModelError, match=r"no variable or output 'm2.vv'.*'m2.v'"):
        sensitivities(model, t, Final("m2.vv"), ["spring.c"])
    with pytest.raises(ltd.ModelError, match=r"no variable or output 'sprng.f'"):
        sensitivities(model, t, SmoothMax(["spring.f", "sprng.f"]), ["spring.c"])
    with pytest.raises(ltd.ModelError, match=r"method must be"):
        sensitivities(model, t, "m2.v", ["spring.c"], method="backward")
    with pytest.raises(ltd.ModelError, match=r"listed twice"):
        sensitivities(model, t, "m2.v", ["spring.c", "spring.c"])


def test_solver_failure_is_a_simulation_error(two_masses):
    model = ltd.compile(two_masses())
    with pytest.raises(ltd.SimulationError, match="IDA_TOO_MUCH_WORK"):
        sensitivities(model, np.linspace(0, 0.1, 3), "m2.v", ["spring.c"], max_num_steps=3)


def small_train_case():
    from ltdmodel.studies.full_braking import build_train

    train = build_train("wedge", 6)
    return train, ltd.compile(train), np.linspace(0.0, 8.0, 81)


@pytest.mark.slow
def test_compiled_sensitivities_match_the_virtual_machine(monkeypatch):
    """By default the sensitivity DAE of a train runs on the compiled kernels with their
    vectorised derivative kernels (codegen.sensitivity_dae_function); forward and adjoint
    gradients are those of the SX virtual machine and agree with each other, and
    ``stats`` says which path ran."""
    from ltdmodel.codegen import library as codegen

    if not codegen.compiler_available():
        pytest.skip("no C compiler: only the virtual machine can run")
    train, model, t = small_train_case()
    # reference and scale near the largest coupler force (about 20 kN here)
    out = [SmoothMax(train.coupling_force_names(), 100, absolute=True, scale=2e4,
                     reference=2e4), Final("s_head", scale=1e2)]
    params = ["h1", "theta", "wave_speed", "slave_lag"]
    tol = {"reltol": 1e-8, "abstol": 1e-10}
    runs = {(method, cg): sensitivities(model, t, out, params, method=method, codegen=cg,
                                        **tol)
            for method in ("forward", "adjoint") for cg in (None, False)}
    for method in ("forward", "adjoint"):
        c, vm = runs[(method, None)], runs[(method, False)]
        assert c.stats["backend"] == "C grouped"
        assert vm.stats["backend"] == "SX VM" and vm.stats["backend_reason"] == "codegen=False"
        np.testing.assert_allclose(c.values, vm.values, rtol=1e-7)  # paths differ in rounding
        assert_close(c.jacobian, vm.jacobian, rtol=1e-5)
    # measured: 3e-6 between the methods at these tolerances
    assert_close(runs[("adjoint", None)].jacobian, runs[("forward", None)].jacobian, rtol=2e-5)
    monkeypatch.setenv("LTDMODEL_CODEGEN", "0")
    forced = sensitivities(model, t, out, params[:1], method="adjoint", **tol)
    assert forced.stats["backend"] == "SX VM"
    assert "LTDMODEL_CODEGEN=0" in forced.stats["backend_reason"]


def test_adjoint_moves_a_reference_far_above_the_maximum():
    """A SmoothMax reference c ten times the largest force makes the quadrature's mean
    exp(rho (y - c)) underflow (~1e-39): the adjoint's backward states fall under abstol
    and its gradient was wrong (55 backward steps, the wrong sign).  sensitivities() then
    runs once more with c at the KS value found, and the adjoint gives the forward
    sensitivities' gradient."""
    train, model, t = small_train_case()
    out = [SmoothMax(train.coupling_force_names(), 100, absolute=True, scale=2e5,
                     reference=2e5)]
    tol = {"reltol": 1e-8, "abstol": 1e-10}
    f = sensitivities(model, t, out, ["h1", "slave_lag"], method="forward", **tol)
    a = sensitivities(model, t, out, ["h1", "slave_lag"], method="adjoint", **tol)
    assert a.stats["ks_reference_moved"] == 1
    assert a.references[out[0].label][0] == pytest.approx(a.values[0], rel=1e-6)
    np.testing.assert_allclose(a.values, f.values, rtol=1e-7)
    assert_close(a.jacobian, f.jacobian, rtol=1e-4)


def dp_consist(tmp_path, wagons=20):
    """A 1+N+1+N distributed-power consist on a graded route with two service
    applications (a release between them), started from equilibrium under traction; the
    calibrated brake (issue 26's case)."""
    (tmp_path / "route.toml").write_text(
        "[gradient]\ndistance_m = [0.0, 500.0, 550.0, 1500.0, 1550.0, 4000.0]\n"
        "per_mille = [0.0, 0.0, -6.0, -6.0, 8.0, 8.0]\n")
    path = tmp_path / "dp.toml"
    path.write_text(f"""name = "dp"
initial_speed_kmh = 60.0
route = "route.toml"
initial_position_m = 700.0
start = "equilibrium"
[driving]
initial_effort = 0.3
[brake]
model = "calibrated"
[[brake.commands]]
time_s = 3.0
kind = "service"
reduction_kPa = 100.0
[[brake.commands]]
time_s = 15.0
kind = "release"
[[brake.commands]]
time_s = 24.0
kind = "service"
reduction_kPa = 140.0
[couplings]
stick_damping_kN_s_per_m = 3000.0
[[vehicles]]
type = "HXD1"
[[vehicles]]
type = "C80"
count = {wagons}
[[vehicles]]
type = "HXD1"
role = "remote"
[[vehicles]]
type = "C80"
count = {wagons}
[tail]
type = "train-tail-device"
[[schedule]]
time_s = 1.0
effort = 0.0
""")
    return path


@pytest.mark.slow
def test_adjoint_of_a_smooth_max_well_below_its_reference(tmp_path):
    """The case of issue 26: on a 1+20+1+20 train, the KS of the buff forces with its
    reference c and scale fixed at the largest buff force of the nominal run (as an
    optimiser or a finite-difference check holds them), evaluated at a slave lag 1 %
    shorter.  Its KS lies well below c, so its quadrature Q = integral of
    sum exp(rho (y - c)) is about 0.002.  The adjoint used to be seeded for Q ~ 1: its
    backward states were 500 times smaller than the gradient they carry, IDAS took 118
    backward steps and returned a zero gradient (the forward method: -18.5).  Rerun seeded
    by 1/Q it agrees with forward sensitivities, and both with central differences of the
    KS values."""
    from ltdmodel.components.train.train import Train

    train = Train.from_toml(dp_consist(tmp_path))
    model = ltd.compile(train)
    names = train.coupling_force_names()
    buff = [(lambda m, n=n: -m.expression(n)) for n in names]
    tol = {"reltol": 1e-6, "abstol": 1e-8}
    t = np.linspace(0.0, 35.0, 3501)
    res = ltd.simulate(model, t, **tol)
    largest = -min(res[n].min() for n in names)
    out = [SmoothMax(buff, 100, scale=largest, reference=largest, label="max_buff")]
    lag = {"slave_lag": 3.465}
    f = sensitivities(model, t[[0, -1]], out, ["slave_lag", "h1"], values=lag,
                      method="forward", **tol)
    a = sensitivities(model, t[[0, -1]], out, ["slave_lag", "h1"], values=lag,
                      method="adjoint", **tol)
    assert a.stats["ks_seed_rescaled"] == 1
    assert a.stats["adjoint_resolved"]
    assert_close(a.jacobian, f.jacobian, rtol=1e-3)
    h = 1e-4 * lag["slave_lag"]
    ks = [sensitivities(model, t[[0, -1]], out, ["slave_lag"], values={"slave_lag": v},
                        method="forward", **tol).values[0]
          for v in (lag["slave_lag"] + h, lag["slave_lag"] - h)]
    assert a.jacobian[0, 0] == pytest.approx((ks[0] - ks[1]) / (2 * h), rel=1e-2)


def small_dp_train():
    from ltdmodel.components.train.brake_commands import BrakeCommand
    from ltdmodel.components.train.schedule import Command
    from ltdmodel.components.train.spec import VehicleSpec
    from ltdmodel.components.train.train import Train
    from ltdmodel.components.vehicles.track import Track

    route = Track(distance=[0.0, 100.0, 150.0, 2000.0], gradient=[0.0, 0.0, -6.0, -6.0])
    return Train.from_types(
        ["HXD1"] + ["C80"] * 3 + [VehicleSpec("HXD1", "remote")] + ["C80"] * 3 + ["TAIL"],
        v0=50 / 3.6, track=route, s0=150.0, start="equilibrium",
        params={"effort0": 0.3, "stick_damping": 3e6},
        schedule=[Command(time=1.0, effort=0.0)],
        brake_commands=[BrakeCommand(2.0, "service", 100e3)])


@pytest.mark.slow
def test_sensitivities_follow_an_equilibrium_start():
    """A train started in equilibrium starts where its gear data put it: h1 and theta
    move the start (the gear strokes that hold the initial traction), and plain runs
    that recompute it (Train.simulate(params=)) see that.  With ``initial`` the start
    function, forward and adjoint include the start's own derivative and agree with
    central differences of KS values computed with the recomputed start; held fixed,
    the derivative w.r.t. h1 is another number (the cause of issue 26's sign)."""
    train = small_dp_train()
    model = ltd.compile(train)
    buff = [(lambda m, n=n: -m.expression(n)) for n in train.coupling_force_names()]
    out = [SmoothMax(buff, 100, scale=1.5e5, reference=1.5e5, label="max_buff")]
    tol = {"reltol": 1e-6, "abstol": 1e-8}
    t = [0.0, 12.0]
    params = ["h1", "theta"]
    start = train.equilibrium_start
    f = sensitivities(model, t, out, params, initial=start, method="forward", **tol)
    a = sensitivities(model, t, out, params, initial=start, method="adjoint", **tol)
    fixed = sensitivities(model, t, out, params, method="adjoint", **tol)
    p0 = model.parameter_vector()
    cd = []
    for name in params:
        v = p0[model.parameter_index(name)]
        h = 1e-3 * v
        ys = [sensitivities(model, t, out, [name], values={name: x}, method="forward",
                            initial=train.equilibrium_start({name: x}), **tol).values[0]
              for x in (v + h, v - h)]
        cd.append((ys[0] - ys[1]) / (2 * h))
    cd = np.array([cd])
    assert_close(f.jacobian, cd, rtol=1e-2)
    assert_close(a.jacobian, cd, rtol=1e-2)
    assert abs(fixed.jacobian[0, 0] - cd[0, 0]) > 0.1 * abs(cd[0, 0])


def test_an_adjoint_that_stepped_over_the_peak_is_rerun():
    """At the train tolerances (reltol 1e-4, abstol 1e-5) the backward run of the buff
    KS of the 8-vehicle train took 19 steps against 890 forward: far from the peak the
    KS integrand is negligible, IDAS's backward steps grew across the peak and the
    gradient came out 1e-26.  sensitivities() sees the step counts and reruns with a
    checkpoint every 10 steps, where the backward run must stop: then the forward
    method's gradient within 2 %."""
    train = small_dp_train()
    model = ltd.compile(train)
    buff = [(lambda m, n=n: -m.expression(n)) for n in train.coupling_force_names()]
    out = [SmoothMax(buff, 100, label="max_buff")]
    tol = {"reltol": 1e-4, "abstol": 1e-5}
    t = np.linspace(0.0, 12.0, 1201)
    f = sensitivities(model, t, out, ["h1", "slave_lag"], method="forward", **tol)
    a = sensitivities(model, t, out, ["h1", "slave_lag"], method="adjoint", **tol)
    assert a.stats["nstepsB_first"] < 0.05 * a.stats["nsteps"]
    assert a.stats["checkpoints_retried"] == 10
    assert a.stats["adjoint_resolved"]
    assert_close(a.jacobian, f.jacobian, rtol=2e-2)


@pytest.mark.parametrize("method", ["forward", "adjoint"])
def test_true_maximum_of_the_two_mass_impact(method, two_masses):
    """The true peak force v0 sqrt(c mu) (mu = m1 m2 / (m1 + m2)) at t* = (pi/2)
    sqrt(mu / c), between grid points: located to 1e-7, and its derivative by Danskin's
    theorem the analytic one, d ln F / d ln c = 1/2, d ln F / d ln m1 = m2 / (2 (m1 + m2)),
    as are the central differences of the true maximum of plain runs."""
    m1, m2, c, v0 = 1000.0, 1500.0, 1e6, 1.0
    model = ltd.compile(two_masses(m1, c, v0))
    mu = m1 * m2 / (m1 + m2)
    t_star = 0.5 * np.pi * np.sqrt(mu / c)
    t = np.linspace(0.0, 2.3 * t_star, 97)  # no grid point at t*
    assert np.min(np.abs(t - t_star)) > 0.2 * (t[1] - t[0])
    out = Maximum("spring.f", absolute=True, label="peak")
    params = ["spring.c", "m1.m", "m2.m"]
    values = {"m2.m": m2}
    res = sensitivities(model, t, out, params, values=values, method=method,
                        normalised=True, **TIGHT)
    peak = res.maxima["peak"]
    assert peak["signal_name"] == "-spring.f"  # compression: f < 0
    assert peak["time"] == pytest.approx(t_star, rel=1e-7)
    assert res.value("peak") == pytest.approx(v0 * np.sqrt(c * mu), rel=1e-8)
    assert peak["value"] == pytest.approx(v0 * np.sqrt(c * mu), rel=1e-8)
    np.testing.assert_allclose(res.jacobian[0], [0.5, m2 / (2 * (m1 + m2)),
                                                 m1 / (2 * (m1 + m2))], atol=1e-6)
    assert not peak["one_sided"]  # the next hump is the window's end, 4 % lower
    p0 = model.parameter_vector(values)
    for j, name in enumerate(params):
        v = p0[model.parameter_index(name)]
        ys = [out.peak(ltd.simulate(model, t, params={**values, name: v * (1 + s)},
                                    **TIGHT))["value"] for s in (1e-4, -1e-4)]
        cd = (ys[0] - ys[1]) / (2e-4 * res.value("peak"))
        assert cd == pytest.approx(res.jacobian[0, j], abs=1e-5)


def two_pairs(c1, c2, m=1000.0, v0=1.0):
    """Two separate two-mass impacts (springs s1, s2): peak forces v0 sqrt(c_k m / 2)."""
    from ltdmodel.modelling.translational import Mass, Spring

    sys = ltd.System("pairs")
    for k, c in ((1, c1), (2, c2)):
        a, b = sys.add(Mass(f"a{k}", m=m, v0=v0)), sys.add(Mass(f"b{k}", m=m))
        sp = sys.add(Spring(f"s{k}", c=c))
        sys.connect(a.flange_b, sp.flange_a)
        sys.connect(sp.flange_b, b.flange_a)
    return ltd.compile(sys)


@pytest.mark.parametrize("method", ["forward", "adjoint"])
def test_a_maximum_between_two_peaks_is_one_sided(method):
    """max(F1, F2) of two impacts with c1 0.5 % above c2: the maximum is F1 now, but 1 %
    less c1 hands it to F2.  The derivative is the current maximiser's (d ln F / d ln c1
    = 1/2, 0 for c2), flagged one-sided with the second peak 0.25 % below; central
    differences at 1e-4 agree with it, at 1 % they measure the secant across the kink,
    (sqrt(1.01) - sqrt(c2 / c1)) / 0.02 = 0.374."""
    c1, c2 = 1.005e6, 1e6
    model = two_pairs(c1, c2)
    t = np.linspace(0.0, 0.05, 101)
    out = Maximum(["s1.f", "s2.f"], absolute=True, label="peak")
    res = sensitivities(model, t, out, ["s1.c", "s2.c"], method=method, normalised=True,
                        **TIGHT)
    peak = res.maxima["peak"]
    assert peak["one_sided"]
    assert peak["signal_name"] == "-s1.f"
    assert peak["second"]["signal_name"] == "-s2.f"
    # between the largest samples of the two (the grid's 0.5 ms spacing costs 0.6 %)
    assert peak["second"]["relative_gap"] == pytest.approx(1 - np.sqrt(c2 / c1), rel=1e-2)
    np.testing.assert_allclose(res.jacobian[0], [0.5, 0.0], atol=1e-6)

    def cd(rel):
        ys = [out.peak(ltd.simulate(model, t, params={"s1.c": c1 * (1 + s)}, **TIGHT)
                       )["value"] for s in (rel, -rel)]
        return (ys[0] - ys[1]) / (2 * rel * res.value("peak"))

    assert cd(1e-4) == pytest.approx(0.5, abs=1e-5)
    assert cd(1e-2) == pytest.approx((np.sqrt(1.01) - np.sqrt(c2 / c1)) / 0.02, rel=1e-4)
    # with a tie tolerance below the gap, the same derivative is not flagged
    tight = Maximum(["s1.f", "s2.f"], absolute=True, tie_tolerance=1e-3, label="peak")
    r = sensitivities(model, t, tight, ["s1.c"], method=method, **TIGHT)
    assert not r.maxima["peak"]["one_sided"]


def test_maximum_errors_name_the_culprit(two_masses):
    model = ltd.compile(two_masses())
    with pytest.raises(ltd.ModelError, match=r"^Maximum: the window must be \(T0, T1\) "
                       r"with T0 < T1, got \(2, 1\)$"):
        Maximum("spring.f", window=(2, 1))
    with pytest.raises(ltd.ModelError, match=r"^Maximum: tie_tolerance must be >= 0, "
                       r"got -1$"):
        Maximum("spring.f", tie_tolerance=-1)
    with pytest.raises(ltd.ModelError, match=r"^Maximum: tolerance_factor must be in "
                       r"\(0, 1\], got 2$"):
        Maximum("spring.f", tolerance_factor=2)
    with pytest.raises(ltd.ModelError, match=r"^Maximum\(w\): no output time lies in the "
                       r"window 0.0101:0.0102 s$"):
        sensitivities(model, np.linspace(0, 0.02, 3), Maximum("spring.f", window=(
            0.0101, 0.0102), label="w"), ["spring.c"])
    with pytest.raises(ltd.ModelError, match=r"no variable or output 'sprng.f'"):
        sensitivities(model, [0.0, 0.01], Maximum(["spring.f", "sprng.f"]), ["spring.c"])


@pytest.mark.slow
def test_true_maximum_of_a_train_forward_adjoint_and_central_differences():
    """The 8-vehicle train's largest buff force (its equilibrium start recomputed): the
    envelope derivative by the forward and the adjoint method agree within 0.1 %, and with
    central differences of the true maximum of plain runs at +-0.1 % within 2 % (measured:
    0.07 to 1.0 %)."""
    train = small_dp_train()
    model = ltd.compile(train)
    buff = [(lambda m, n=n: -m.expression(n)) for n in train.coupling_force_names()]
    out = Maximum(buff, label="max_buff")
    tol = {"reltol": 1e-6, "abstol": 1e-8}
    t = np.linspace(0.0, 12.0, 1201)
    params = ["h1", "slave_lag", "veh4.mass"]
    start = train.equilibrium_start
    f = sensitivities(model, t, out, params, initial=start, method="forward", **tol)
    a = sensitivities(model, t, out, params, initial=start, method="adjoint", **tol)
    assert not f.maxima["max_buff"]["one_sided"]  # the next peak is 8 % lower
    np.testing.assert_allclose(a.jacobian, f.jacobian, rtol=1e-3)
    p0 = model.parameter_vector()
    cd = []
    for name in params:
        v = p0[model.parameter_index(name)]
        h = 1e-3 * v
        ys = [out.peak(ltd.simulate(model, t, params={name: x}, initial=start({name: x}),
                                    progress=False, **tol))["value"] for x in (v + h, v - h)]
        cd.append((ys[0] - ys[1]) / (2 * h))
    np.testing.assert_allclose(f.jacobian[0], cd, rtol=2e-2)


@pytest.mark.slow
def test_adjoint_of_a_true_maximum_at_a_stick_slip_peak():
    """The sample consist's largest buff force over 20 s (cpl6 at 19.41 s): there the
    derivative of the force moves fast with time (d ln F / d ln h1 by about 0.9 per ms),
    and at reltol 1e-6 the adjoint of the point functional, limited by the forward run's
    states (not by its seed or checkpoints), was 7 % (h1) and 25 % (ramp_rate) off forward
    sensitivities.  A Maximum's runs now use tolerances 100 times tighter, its t* located
    on a plain run at those: the two methods agree to 1e-3, and with central differences
    of the true maximum of plain runs (at the same tolerances, +-1e-4) within 2 %."""
    from pathlib import Path

    from ltdmodel.components.train.run import consist_train

    consist = Path(__file__).resolve().parents[2] / "studies" / "consists" / "dp_2p40p1.toml"
    train = consist_train(consist)
    model = ltd.compile(train)
    buff = [(lambda m, n=n: -m.expression(n)) for n in train.coupling_force_names()]
    t = np.linspace(0.0, 20.0, 2001)
    tol = {"reltol": 1e-6, "abstol": 1e-8, "max_num_steps": 2_000_000}
    params = ["h1", "ramp_rate"]
    start = train.equilibrium_start

    def run(method, **kw):
        return sensitivities(model, t, Maximum(buff, label="max_buff", **kw), params,
                             initial=start, method=method, normalised=True, **tol)

    old = {m: run(m, tolerance_factor=1.0) for m in ("forward", "adjoint")}
    apart = np.abs(old["adjoint"].jacobian - old["forward"].jacobian) / np.abs(
        old["forward"].jacobian)
    assert apart[0, 1] > 0.1  # the caller's tolerances: ramp_rate far off
    f, a = run("forward"), run("adjoint")
    assert f.maxima["max_buff"]["reltol"] == pytest.approx(1e-8)
    assert f.maxima["max_buff"]["signal_name"] == a.maxima["max_buff"]["signal_name"]
    np.testing.assert_allclose(a.jacobian, f.jacobian, rtol=1e-3)
    tight = {"reltol": 1e-8, "abstol": 1e-10, "max_num_steps": 2_000_000}
    out = Maximum(buff, label="max_buff")
    p0 = model.parameter_vector()
    cd = []
    for name in params:
        v = p0[model.parameter_index(name)]
        ys = [out.peak(ltd.simulate(model, t, params={name: x}, initial=start({name: x}),
                                    progress=False, **tight))["value"]
              for x in (v * (1 + 1e-4), v * (1 - 1e-4))]
        cd.append((ys[0] - ys[1]) / (2e-4 * a.values[0]))
    np.testing.assert_allclose(a.jacobian[0], cd, rtol=2e-2)


def test_a_maximum_runs_at_tightened_tolerances(two_masses):
    """A Maximum's runs use the caller's reltol times its tolerance_factor (0.01 by
    default), not below 1e-10; a factor of 1 keeps the caller's tolerances."""
    model = ltd.compile(two_masses())
    t = np.linspace(0.0, 0.05, 51)
    for tol, factor, expected in (({}, 0.01, 1e-8), ({"reltol": 1e-9, "abstol": 1e-11},
                                                     0.01, 1e-10), ({}, 1.0, 1e-6)):
        out = Maximum("spring.f", absolute=True, label="peak", tolerance_factor=factor)
        r = sensitivities(model, t, out, ["spring.c"], **tol)
        assert r.maxima["peak"]["reltol"] == pytest.approx(expected, rel=1e-12)
        assert r.maxima["peak"]["abstol"] == pytest.approx(expected / 100, rel=1e-12)
