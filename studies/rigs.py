"""Rigs that studies, tests and benchmarks share (moved here from studies/ so that none of
them imports another's module): the paper's 1+1 train and its full-service stop
(Table 3 quantities), and the two-wagon shunting impact (section 3.1).

* the paper's train: :func:`consist_path`, :func:`build_train`, :func:`run_braking`,
  :func:`analyse` (Table 3: distance, time, largest coupler force and where);
  ``T_END``, ``DT``, ``TOLERANCES`` of the validated runs (docs/validation.md);
* the two-wagon impact: :func:`build_impact`, :func:`first_cycle`,
  :func:`simulate_speed`, :func:`analyse_impact`, :func:`run_speeds`;
* the bench test of one MT-2 gear (section 3.2): :func:`build_bench`,
  :func:`simulate_case`, :func:`branch_force`, :func:`analyse_case`, :func:`run_case`;
* :func:`series` and :func:`stop_time` (components.train.outputs).

The studies (studies/full_braking.py, studies/shunting_impact.py, studies/bench_test.py)
re-export these under their former names.
"""

import time
import time as _time
from importlib import resources

import casadi as ca
import numpy as np
from ltdmodel.components.data.catalogue import draft_gear
from ltdmodel.components.data.consist import load_consist
from ltdmodel.components.draft_gears.coupling import Coupling
from ltdmodel.components.draft_gears.lookup_table_gear import LookupTableGear
from ltdmodel.components.draft_gears.wedge_spring_gear import WedgeSpringGear
from ltdmodel.components.train.outputs import STOP_SPEED, series, stop_time
from ltdmodel.components.train.spec import BRAKE_MODELS, PARAMETERS, VehicleSpec
from ltdmodel.components.train.spec import TOLERANCES as TRAIN_TOLERANCES
from ltdmodel.components.train.train import Train
from ltdmodel.components.vehicles.vehicle import Vehicle

import ltdmodel as ltd
from ltdmodel.modelling.translational import Fixed, PrescribedMotion

__all__ = ["add_brake_model", "DT",
           "STOP_SPEED", "T_END", "TOLERANCES", "analyse", "analyse_impact",
           "build_impact", "build_train", "consist_path", "first_cycle", "run_braking",
           "run_speeds", "series", "simulate_speed", "stop_time", "build_bench",
           "simulate_case", "branch_force", "analyse_case", "run_case", "Y0"]

# -- the paper's train and its full-service stop (paper section 4.1) ---------------------------

T_END = 100.0  # s
#: s, output grid.  It only samples the trajectory (IDAS interpolates; the first step is
#: fixed below), but the run-in's force spikes last tens of milliseconds: sampled every
#: 0.1 s the wedge's maximum is the middle-rear 1,588 kN and misses a front-half spike
#: that reaches 1,604 kN on a 10 ms grid and 1,614 kN on a 5 ms one (docs/validation.md)
DT = 0.01
#: accuracy the outputs need (docs/validation.md): reltol 1e-4 and abstol 1e-5 on the
#: scaled states (0.01 mm/s, 0.01 mm of stroke, 10 N of gear force, 1 Pa).  With the
#: calibrated brake the run-in is an impact and 1e-3 / 1e-4 moved the maximum force by 4 %;
#: 1e-4 / 1e-5 agrees with 1e-5 / 1e-6 within 1 kN.  step0: IDAS's
#: first step (s), the one it took by itself on the former 0.1 s grid, so that the
#: trajectory is the validated one on any output grid
TOLERANCES = {**TRAIN_TOLERANCES, "step0": 1e-4}


def consist_path(name="shuohuang_1p1.toml"):
    return resources.files("ltdmodel.studies") / "consists" / name


def proxy_wagons(locomotives=2):
    """The wagons of a small train of a study's vehicles, whose kernels are compiled ahead
    on a machine's first build (ltdmodel.codegen.ahead): two behind each locomotive, at
    least four (its kernels those of the 212- and the 848-vehicle trains, both gears;
    one behind each of 8 locomotives left the wagon-wagon gear out)."""
    return max(4, 2 * locomotives)


def build_train(gear="wedge", wagons=None, speed_kmh=79.6, params=None, consist=None,
                locomotives=2, tables="softplus", brake_commands=None, **train_kw):
    """The study's train: the consist file, or ``wagons`` wagons split evenly behind
    ``locomotives`` HXD1 (tail device kept); params override the file's values;
    ``tables``: the gears' corner rounding (components.draft_gears.friction_gear, "softplus" or
    "box"); brake_commands: a brake-command schedule instead of the file's single
    application (its command_time_s and reduction_kPa are then dropped); further
    keywords (track, efforts) go to the Train."""
    spec = load_consist(consist or consist_path())
    vehicles = list(spec.vehicles)
    if wagons is not None:
        if locomotives < 1 or wagons < locomotives:
            raise ltd.ModelError(f"need at least one locomotive and one wagon behind each, "
                                 f"got {locomotives} locomotives for {wagons} wagons")
        tail = [v for v in vehicles if v.type in ("TAIL", "train-tail-device")]
        split = np.diff(np.linspace(0, wagons, locomotives + 1).round().astype(int))
        vehicles = []
        for i, n in enumerate(split):
            vehicles += [VehicleSpec("HXD1", "master" if i == 0 else "slave")]
            vehicles += [VehicleSpec("C80")] * int(n)
        vehicles += tail
    p = dict(spec.params)
    if sum(v.type == "HXD1" for v in vehicles) < 2:
        p.pop("slave_lag", None)  # no remote locomotive: the radio lag would be a no-op
    if brake_commands:
        p.pop("t_brake", None)
        p.pop("reduction", None)
    if train_kw.get("brake") == "pneumatic":  # the file's calibrated pipe law does not apply
        p = {k: v for k, v in p.items()
             if k not in PARAMETERS or PARAMETERS[k].when != "calibrated"}
    p.update(params or {})
    return Train(spec.name, vehicles, gear=gear, v0=speed_kmh / 3.6, params=p,
                 gear_options={"tables": tables} if tables != "softplus" else None,
                 brake_commands=brake_commands, **train_kw)


def run_braking(train, *, t_end=T_END, params=None, progress=None, dt=DT, model=None,
                **options):
    """Compile (unless ``model``, the train's compiled model, is given) and simulate on a
    grid of dt (s); returns (model, result, compile time s)."""
    tc = time.perf_counter()
    model = ltd.compile(train) if model is None else model
    compile_time = time.perf_counter() - tc
    opts = dict(TOLERANCES)
    opts.update(options)
    t = np.linspace(0.0, t_end, int(round(t_end / dt)) + 1)
    res = ltd.simulate(model, t, params=params, progress=progress, **opts)
    return model, res, compile_time + res.build_time


#: the Table 3 quantities of :func:`analyse` that every braking study reports (JSON keys)
HEADLINE = ("braking_distance_m", "braking_time_s", "max_coupler_force_kN",
            "max_force_vehicle", "max_force_wagon")


def analyse(train, res, t_cmd=None):
    """Table 3 quantities of a run (see the module docstring); t_cmd: the brake command
    time (s, default the parameter t_brake)."""
    t = res.t
    t_cmd = res.param("t_brake") if t_cmd is None else t_cmd
    names = ["veh1.v", "s_head"] + train.coupling_force_names()
    Y = series(res, names)
    v, s, F = Y[0], Y[1], Y[2:]
    ts = stop_time(t, v)
    upto = t <= (ts if np.isfinite(ts) else t[-1])
    Fa = np.abs(F[:, upto])
    j, k = np.unravel_index(int(np.argmax(Fa)), Fa.shape)
    dist = float(np.interp(ts, t, s) - np.interp(t_cmd, t, s)) if np.isfinite(ts) else float("nan")
    return {
        "braking_distance_m": dist,
        "braking_time_s": ts - t_cmd,
        "max_coupler_force_kN": float(Fa[j, k] / 1e3),
        "max_force_vehicle": int(j + 1),
        "max_force_wagon": train.wagon_number[j],
        "max_force_signed_kN": float(F[j, np.flatnonzero(upto)[k]] / 1e3),
        "max_force_time_s": float(t[upto][k]),
        "profile_kN": Fa.max(axis=1) / 1e3,
        "v": v, "s": s,
    }



def add_gear_and_wagons(p):
    """The --gear and --wagons options of the braking studies (argparse parser p)."""
    from ltdmodel.cli.study import integer

    p.add_argument("--gear", choices=("lookup", "wedge"), default="wedge",
                   help="draft gear model (default wedge)")
    p.add_argument("--wagons", type=integer(2), default=None,
                   help="number of wagons, split evenly behind the two locomotives "
                        "(default: the consist file's 210)")


def add_brake_model(p):
    """The --brake option of the braking studies (argparse parser p)."""
    p.add_argument("--brake", choices=BRAKE_MODELS, default="calibrated",
                   help="brake model: calibrated (default, the validated pipe law) or "
                        "pneumatic (pipe, valves and reservoirs as states of the DAE)")


def timing_report(r):
    """The last line of a braking study's report: compile and integration times, steps."""
    return (f"compile {r['compile_time_s']:.2f} s, integrate {r['wall_time_s']:.2f} s, "
            f"{r['solver_steps']} IDAS steps")


# -- the two-wagon shunting impact (paper section 3.1) -----------------------------------------

KMH, KN, MM = 1 / 3.6, 1e3, 1e-3
MASS = 93e3  # kg, both wagons (section 3.1)
SPEEDS_KMH = (4.0, 6.0, 7.0, 8.0)
T_IMPACT, N_OUT = 1.0, 4001  # s; 0.25 ms output interval
#: Default Davis resistance of vehicle.py (loaded wagon, N/kN).
DAVIS = (0.92, 0.0048, 0.000125)


def build_impact(gear, mass=MASS, davis=DAVIS, gap=0.010, **coupling_kw):
    """The two wagons and their connection; the impacting wagon is behind (its front
    flange on the unit's flange_a), so the unit's ``s_rel`` is the elongation."""
    mt2 = draft_gear("MT-2")
    sys_ = ltd.System("shunting")
    hitter = sys_.add(Vehicle("impacting", mass, davis=davis))
    target = sys_.add(Vehicle("impacted", mass, davis=davis))
    unit = sys_.add(Coupling("unit", mt2, mt2, model=gear, gap=gap, **coupling_kw))
    sys_.connect(hitter.front, unit.flange_a)
    sys_.connect(unit.flange_b, target.rear)
    return sys_


def first_cycle(t, stroke, v_rel):
    """Index one past the end of the first loading-unloading cycle (see module doc)."""
    peak = int(np.argmin(stroke))
    after = np.arange(peak + 1, t.size)
    back = after[stroke[after] > -0.01 * MM]
    again = after[(v_rel[after] < 0) & (v_rel[after - 1] >= 0)]
    ends = [a[0] for a in (back, again) if a.size]
    return (min(ends) if ends else t.size - 1) + 1


def simulate_speed(model, speed, t=None):
    """One impact at ``speed`` (m/s); returns the Result."""
    t = np.linspace(0.0, T_IMPACT, N_OUT) if t is None else t
    return ltd.simulate(model, t, initial={"impacting.v": speed})


def analyse_impact(gear, speed_kmh, res, wall):
    """The JSON object of one impact and the first cycle's (per-gear stroke m,
    compression force N)."""
    t = res.t
    stroke, f, v_rel = res["unit.stroke"], res["unit.f"], res["unit.v_rel"]
    end = first_cycle(t, stroke, v_rel)
    cyc = slice(0, end)
    P = res["unit.power"][cyc]
    w_in = float(np.trapezoid(np.maximum(P, 0.0), t[cyc]))
    w_out = float(np.trapezoid(np.maximum(-P, 0.0), t[cyc]))
    out = {
        "gear": gear,
        "speed_kmh": speed_kmh,
        "max_coupler_force_kN": float(-f[cyc].min() / KN),
        "max_stroke_mm": float(-stroke[cyc].min() / 2 / MM),
        "energy_absorbed_kJ": (w_in - w_out) / 1e3,
        "absorption_ratio": (w_in - w_out) / w_in if w_in > 0 else 0.0,
        "velocities_after_ms": [float(res["impacting.v"][end - 1]),
                                float(res["impacted.v"][end - 1])],
        "wall_time_s": wall,
    }
    return out, (-stroke[cyc] / 2, -f[cyc])


def run_speeds(gear, speeds_kmh=SPEEDS_KMH, **build_kw):
    """All impacts of one gear model on one compiled model: (objects, loops)."""
    model = ltd.compile(build_impact(gear, **build_kw))
    results, loops = [], []
    for kmh in speeds_kmh:
        tw = _time.perf_counter()
        res = simulate_speed(model, kmh * KMH)
        r, loop = analyse_impact(gear, kmh, res, 0.0)
        r["wall_time_s"] = _time.perf_counter() - tw
        results.append(r)
        loops.append(loop)
    return results, loops


# -- the bench test of one MT-2 gear (paper section 3.2) ---------------------------------------

Y0 = 40 * MM
#: Table 1: (amplitude m, frequency Hz); 20 mm at 10 Hz is in both rows, run once.
TABLE_1 = [(a * MM, 10.0) for a in (5, 10, 15, 20)] + [(20 * MM, f) for f in (1, 5, 15)]
PROBE_MM = (30, 40, 50)
POINTS_PER_CYCLE = 400
CYCLES = 2


def build_bench(gear, amplitude, frequency, **gear_kw):
    """Fixed support - gear - prescribed motion, for one (A m, f Hz).  Returns the
    System; the gear is ``bench.gear``."""
    data = draft_gear("MT-2")
    cls = {"lookup": LookupTableGear, "wedge": WedgeSpringGear}[gear]
    sys_ = ltd.System("bench")
    ground = sys_.add(Fixed("ground"))
    g = sys_.add(cls.from_data("gear", data, gap=0.0, s_rel0=-Y0, **gear_kw))
    w = 2 * np.pi * frequency
    # flange_b moves backwards by dy/dt: s_rel = -y
    ram = sys_.add(PrescribedMotion("ram", lambda t: -amplitude * w * ca.cos(w * t)))
    sys_.connect(ground.flange, g.flange_a)
    sys_.connect(g.flange_b, ram.flange)
    return sys_


def initial_force(gear, amplitude, frequency):
    """Loading-curve force (N, compression positive) at y0 and the t = 0 stroke rate."""
    data = draft_gear("MT-2")
    if gear == "lookup":
        return float(np.interp(Y0, data.loading_stroke, data.loading_force))
    wd = data.wedge
    t = np.tan(wd.theta)
    mu = wd.friction(2 * np.pi * frequency * amplitude)
    return float(np.interp(Y0, wd.spring_stroke, wd.spring_force) * t / (t - mu))


def simulate_case(gear, amplitude, frequency, cycles=CYCLES, points=POINTS_PER_CYCLE,
                  **gear_kw):
    """Run one case; returns (t, stroke y m, force N compression positive, Result)."""
    model = ltd.compile(build_bench(gear, amplitude, frequency, **gear_kw))
    t = np.linspace(0.0, cycles / frequency, cycles * points + 1)
    F0 = initial_force(gear, amplitude, frequency)
    res = ltd.simulate(model, t, initial={"gear.F": -F0})
    return t, -res["gear.s_rel"], -res["gear.f"], res


def branch_force(y, F, rising, at):
    """Force on one branch (rising: dy > 0) at stroke ``at`` (m), or None if outside."""
    dy = np.gradient(y)
    mask = dy > 0 if rising else dy < 0
    ys, fs = y[mask], F[mask]
    if ys.size < 2 or not ys.min() - 1e-6 <= at <= ys.max() + 1e-6:
        return None
    order = np.argsort(ys)
    return float(np.interp(at, ys[order], fs[order]))


def analyse_case(gear, amplitude, frequency, t, y, F, res, wall):
    """The JSON object of one case, from the last full cycle."""
    n = POINTS_PER_CYCLE
    last = slice(t.size - 1 - n, t.size)
    yl, Fl = y[last], F[last]
    energy = float(np.trapezoid(res["gear.power"][last], t[last]))
    return {
        "gear": gear,
        "amplitude_mm": amplitude / MM,
        "frequency_hz": frequency,
        "max_velocity_kmh": 2 * np.pi * frequency * amplitude / KMH,
        "max_force_kN": float(Fl.max() / KN),
        "energy_per_cycle_kJ": energy / 1e3,
        "loading_force_kN_at_mm": _probe(yl, Fl, True),
        "unloading_force_kN_at_mm": _probe(yl, Fl, False),
        "wall_time_s": wall,
    }


def _probe(y, F, rising):
    out = {}
    for mm in PROBE_MM:
        f = branch_force(y, F, rising, mm * MM)
        out[str(mm)] = None if f is None else f / KN
    return out


def run_case(gear, amplitude, frequency, **gear_kw):
    """One case: (JSON object, loop arrays (y m, F N) of the last cycle)."""
    tw = _time.perf_counter()
    t, y, F, res = simulate_case(gear, amplitude, frequency, **gear_kw)
    wall = _time.perf_counter() - tw
    n = POINTS_PER_CYCLE
    return analyse_case(gear, amplitude, frequency, t, y, F, res, wall), (y[-n - 1:],
                                                                          F[-n - 1:])
