"""Issues 22 and 23: the fused residual and Jacobian (ltdmodel.codegen.fused) against the MX
path of the kernels, on one and on two threads, in one process.

    PYTHONPATH=. python benchmarks/bench_fused.py [--cases full-calibrated,full-pneumatic,
        emergency-pneumatic] [--wagons N] [--big] [--out PATH]

For each case (``ltd run full-braking``'s 212-vehicle train with the calibrated or the
pneumatic brake, ``ltd run emergency-braking``'s with the pneumatic brake; their grids and
``rigs.TOLERANCES``) and each path (the MX graph of the kernels: the library before the
fused program; fused on 1 thread; fused on 2 threads):

* one call of daeF and of jacF alone at the state of the run at ``--at`` s: CPU and wall
  microseconds (the least of five batches);
* one whole integration: steps, CPU and wall seconds, per step, and IDAS's own per-call
  times of the residual and the Jacobian (``record_time``: CPU of the process, so both
  threads, and wall);
* whether the three runs' states are identical (they must be: the same operations).

``--calls``: only the calls alone, the three paths interleaved round after round (the
steadiest comparison on a shared machine), into ``--out``_calls.txt and .json.
``--big``: once also the 848-vehicle integration (benchmarks/bench_build.py's train) on
the MX path and fused on 2 threads.  The machine's load average is printed beside each
measurement: the machine is shared (2 cores, other sessions), two threads gain less under
load than on a quiet machine.  Writes ``--out``.txt and .json (default
benchmarks/results/bench_fused).
"""

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from ltdmodel.studies import emergency_braking, rigs

import ltdmodel as ltd
from ltdmodel.codegen import library

#: s: the simulated span of each case
CASES = {"full-calibrated": ("full", "calibrated"), "full-pneumatic": ("full", "pneumatic"),
         "emergency-pneumatic": ("emergency", "pneumatic")}
T_END = {"full": rigs.T_END, "emergency": emergency_braking.T_END}
#: the paths compared: (name, codegen options, threads)
#: (the two fused paths' options differ only so that each has an integrator of its own:
#: IDAS's statistics add up over the runs of one integrator)
PATHS = [("MX path", {"fused": False}, 1), ("fused, 1 thread", {}, 1),
         ("fused, 2 threads", {"fused": True}, 2)]

lines = []


def say(text):
    print(text, flush=True)
    lines.append(text)


def load():
    return "load " + " ".join(f"{v:.2f}" for v in os.getloadavg())


def build(kind, brake, wagons):
    if kind == "full":
        return rigs.build_train("wedge", wagons, brake=brake)
    return emergency_braking.build("wedge", wagons, brake=brake)


def timed_call(f, inputs, repeat, batches=5):
    """(CPU us, wall us) per evaluation of ``f`` through its C buffer: the least of
    ``batches`` batches of ``repeat`` calls each."""
    buf, ev = f.buffer()
    keep = [np.ascontiguousarray(v, dtype=float) for v in inputs]
    for i, v in enumerate(keep):
        if v.size:
            buf.set_arg(i, memoryview(v))
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    for i, o in enumerate(outs):
        if o.size:
            buf.set_res(i, memoryview(o))
    ev()
    cpu = wall = float("inf")
    for _ in range(batches):
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(repeat):
            ev()
        cpu = min(cpu, (time.process_time() - c0) / repeat * 1e6)
        wall = min(wall, (time.perf_counter() - w0) / repeat * 1e6)
    return cpu, wall


def integrate(model, t, codegen, threads):
    library.set_threads(threads)
    load0 = load()
    res = ltd.simulate(model, t, progress=False, record_time=True, codegen=codegen,
                       **rigs.TOLERANCES)
    st = res.stats
    n = st["nsteps"]
    row = {"steps": n, "cpu_s": res.cpu_time, "wall_s": res.wall_time,
           "cpu_us_per_step": 1e6 * res.cpu_time / n,
           "wall_us_per_step": 1e6 * res.wall_time / n, "load_before": load0,
           "load_after": load(), "backend_reason": st.get("backend_reason")}
    for name, f in (("residual", "daeF"), ("jacobian", "jacF")):
        calls = max(int(st.get(f"n_call_{f}", 0)), 1)
        row[f"{name}_calls"] = calls
        row[f"{name}_cpu_us"] = 1e6 * st.get(f"t_proc_{f}", 0.0) / calls
    return row, res


def case(name, wagons, at):
    kind, brake = CASES[name]
    model = ltd.compile(build(kind, brake, wagons))
    t = np.linspace(0.0, T_END[kind], int(round(T_END[kind] / rigs.DT)) + 1)
    say(f"{name}: nx {model.nx}, nz {model.nz}, T {T_END[kind]:.0f} s")
    out, states = {"case": name, "nx": model.nx, "paths": {}}, []
    for pname, codegen, threads in PATHS:
        row, res = integrate(model, t, codegen, threads)
        states.append(res.x)
        k = int(np.argmin(np.abs(t - at)))
        xs = res.x[:, k] / model.state_nominal
        daeF, jacF = library.grouped_library_functions(model, **codegen)
        library.set_threads(threads)
        args = [np.array([t[k]]), xs, np.zeros(model.nz), model.parameter_vector(),
                np.zeros(0)]
        row["daeF_alone_cpu_us"], row["daeF_alone_wall_us"] = timed_call(daeF, args, 200)
        row["jacF_alone_cpu_us"], row["jacF_alone_wall_us"] = timed_call(jacF, args, 50)
        row["call_load"] = load()
        out["paths"][pname] = row
        say(f"  {pname:17s} {row['steps']:6d} steps, CPU {row['cpu_s']:6.2f} s, wall "
            f"{row['wall_s']:6.2f} s ({T_END[kind] / row['wall_s']:.1f}x real time wall, "
            f"{T_END[kind] / row['cpu_s']:.1f}x CPU); per step CPU "
            f"{row['cpu_us_per_step']:.0f} us, wall {row['wall_us_per_step']:.0f} us; "
            f"{row['load_before']} / {row['load_after']}")
        say(f"    in the run (IDAS's record_time, CPU of both threads): residual "
            f"{row['residual_calls']} x {row['residual_cpu_us']:.0f} us, Jacobian "
            f"{row['jacobian_calls']} x {row['jacobian_cpu_us']:.0f} us")
        say(f"    alone: daeF CPU {row['daeF_alone_cpu_us']:.0f} / wall "
            f"{row['daeF_alone_wall_us']:.0f} us, jacF CPU {row['jacF_alone_cpu_us']:.0f} "
            f"/ wall {row['jacF_alone_wall_us']:.0f} us ({row['call_load']})")
    out["identical_states"] = all(s.shape == states[0].shape and np.array_equal(s, states[0])
                                  for s in states)
    base = out["paths"][PATHS[0][0]]
    for pname, _, _ in PATHS[1:]:
        r = out["paths"][pname]
        say(f"  {pname} / MX path: integration wall {r['wall_s'] / base['wall_s']:.2f}, CPU "
            f"{r['cpu_s'] / base['cpu_s']:.2f}; daeF alone wall "
            f"{r['daeF_alone_wall_us'] / base['daeF_alone_wall_us']:.2f}, jacF alone wall "
            f"{r['jacF_alone_wall_us'] / base['jacF_alone_wall_us']:.2f}")
    say(f"  the three runs' states identical: {out['identical_states']}")
    return out


def big():
    """The 848-vehicle integration (bench_build's train): MX path and fused, 2 threads."""
    model = ltd.compile(rigs.build_train("wedge", 840, locomotives=8))
    t = np.linspace(0.0, rigs.T_END, int(round(rigs.T_END / rigs.DT)) + 1)
    out = {"case": "848 vehicles, full-service calibrated", "nx": model.nx, "paths": {}}
    say(f"848 vehicles: nx {model.nx}")
    for pname, codegen, threads in (PATHS[0], PATHS[2]):
        row, _ = integrate(model, t, codegen, threads)
        out["paths"][pname] = row
        say(f"  {pname:17s} {row['steps']:6d} steps, CPU {row['cpu_s']:6.2f} s, wall "
            f"{row['wall_s']:6.2f} s; residual CPU {row['residual_cpu_us']:.0f} us, "
            f"Jacobian CPU {row['jacobian_cpu_us']:.0f} us; {row['load_before']} / "
            f"{row['load_after']}")
    return out


def calls(name, wagons, rounds=3):
    """daeF and jacF alone on the three paths, interleaved round after round in this
    process (the steadiest comparison on a shared machine: each round's three paths see
    about the same load), at the model's start."""
    kind, brake = CASES[name]
    model = ltd.compile(build(kind, brake, wagons))
    fs = {p: library.grouped_library_functions(model, **cg) for p, cg, _ in PATHS}
    xs = model.state_start / model.state_nominal
    args = [np.array([1.0]), xs, np.zeros(model.nz), model.parameter_vector(), np.zeros(0)]
    rows = []
    for k in range(rounds):
        for pname, _, threads in PATHS:
            library.set_threads(threads)
            daeF, jacF = fs[pname]
            (dc, dw), (jc, jw) = timed_call(daeF, args, 200), timed_call(jacF, args, 50)
            rows.append({"round": k, "path": pname, "daeF_cpu_us": dc, "daeF_wall_us": dw,
                         "jacF_cpu_us": jc, "jacF_wall_us": jw, "load": load()})
            say(f"  {name} round {k} {pname:17s} daeF CPU {dc:.0f} / wall {dw:.0f} us, jacF "
                f"CPU {jc:.0f} / wall {jw:.0f} us ({load()})")
    library.set_threads(None)
    med = {p: {q: float(np.median([r[q] for r in rows if r["path"] == p]))
               for q in ("daeF_cpu_us", "daeF_wall_us", "jacF_cpu_us", "jacF_wall_us")}
           for p, _, _ in PATHS}
    base = med[PATHS[0][0]]
    for p, _, _ in PATHS[1:]:
        say(f"  {name} {p} / MX path (medians): daeF CPU "
            f"{med[p]['daeF_cpu_us'] / base['daeF_cpu_us']:.2f}, wall "
            f"{med[p]['daeF_wall_us'] / base['daeF_wall_us']:.2f}; jacF CPU "
            f"{med[p]['jacF_cpu_us'] / base['jacF_cpu_us']:.2f}, wall "
            f"{med[p]['jacF_wall_us'] / base['jacF_wall_us']:.2f}")
    return {"case": name, "rounds": rows, "medians": med}


def markdown(runs):
    """The table of docs/architecture.md (section 4, "The fused program, measured") from the
    results' runs."""
    out = ["| case | path | steps | CPU (s) | wall (s) | residual in the run (us CPU) | "
           "Jacobian in the run (us CPU) | daeF alone (us CPU / wall) | jacF alone (us CPU / "
           "wall) | load before / after |", "|" + "---|" * 10]
    for run in runs:
        for name, r in run["paths"].items():
            alone = [f"{r[k + '_cpu_us']:.0f} / {r[k + '_wall_us']:.0f}"
                     if k + "_cpu_us" in r else "-" for k in ("daeF_alone", "jacF_alone")]
            out.append(f"| {run['case']} | {name} | {r['steps']:,} | {r['cpu_s']:.2f} | "
                       f"{r['wall_s']:.2f} | {r['residual_cpu_us']:.0f} | "
                       f"{r['jacobian_cpu_us']:.0f} | {alone[0]} | {alone[1]} | "
                       f"{r['load_before'].split()[1]} / {r['load_after'].split()[1]} |")
    return "\n".join(out)


DOC = Path(__file__).resolve().parent.parent / "docs" / "architecture.md"
JSON = Path(__file__).resolve().parent / "results" / "bench_fused.json"
DOC_BEGIN = "<!-- bench_fused:begin (generated: bench_fused.py --write-docs) -->"
DOC_END = "<!-- bench_fused:end -->"


def docs_block(results):
    """docs/architecture.md's block: the run's date and load, then :func:`markdown`."""
    return (f"One run of `benchmarks/bench_fused.py` ({results['date']}, load average "
            f"{results['load_start']} at the start; `benchmarks/results/bench_fused.txt`).\n\n"
            + markdown(results["runs"]))


def write_docs(path=DOC):
    text = path.read_text()
    a, b = text.index(DOC_BEGIN) + len(DOC_BEGIN), text.index(DOC_END)
    path.write_text(text[:a] + "\n" + docs_block(json.loads(JSON.read_text())) + "\n"
                    + text[b:])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--wagons", type=int, default=None)
    ap.add_argument("--at", type=float, default=10.0)
    ap.add_argument("--big", action="store_true")
    ap.add_argument("--out", default="benchmarks/results/bench_fused")
    ap.add_argument("--calls", action="store_true", help="only daeF and jacF alone, the "
                    "paths interleaved (writes OUT_calls.txt and .json)")
    ap.add_argument("--markdown", metavar="JSON", help="print the docs' table of a results "
                    "file and exit")
    ap.add_argument("--write-docs", action="store_true", help="only regenerate "
                    "docs/architecture.md's block from benchmarks/results/bench_fused.json")
    a = ap.parse_args()
    if a.write_docs:
        write_docs()
        return
    if a.markdown:
        print(markdown(json.loads(Path(a.markdown).read_text())["runs"]))
        return
    if a.calls:
        say(f"bench_fused --calls ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
            f"{os.cpu_count()} cores, shared; {load()} at the start)")
        out = [calls(c, a.wagons) for c in a.cases.split(",")]
        Path(a.out + "_calls.txt").write_text("\n".join(lines) + "\n")
        Path(a.out + "_calls.json").write_text(json.dumps({"cases": out}, indent=1) + "\n")
        return
    date = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
    load_start = " ".join(f"{v:.2f}" for v in os.getloadavg())
    say(f"bench_fused ({date}, {os.cpu_count()} cores, shared; {load()} at the start)")
    runs = [case(c, a.wagons, a.at) for c in a.cases.split(",")]
    if a.big:
        runs.append(big())
    say(f"done; {load()}")
    Path(a.out + ".txt").write_text("\n".join(lines) + "\n")
    Path(a.out + ".json").write_text(json.dumps(
        {"date": date, "load_start": load_start, "runs": runs}, indent=1) + "\n")


if __name__ == "__main__":
    main()
