"""The grouping pass (ltdmodel/compiler/grouping.py) of a commit (``--against``, read from
git) and of this tree, on the same passes' results, and the cold C phase with and without
this tree's merging of single-instance structures (issue 23: the 848-vehicle cold build).

    PYTHONPATH=. python benchmarks/bench_group9.py [--against main] [--cases 212-wedge
        848-wedge] [--repeats 3] [--c-phase] [--out benchmarks/results/bench_group9]

(a) Per case, in one process: the train (bench_build.py's cases) and the passes before the
grouping pass once; then ``group_by_type`` of the base's module and of this tree's on the
same arguments, ``--repeats`` times each in alternating order (CPU time of the process and
wall time).  "Same arithmetic": the two grouped DAEs' ode, alg and Jacobian at the model's
start perturbed at random, compared bit for bit; "same DAE": their digests
(tests/compiler/test_grouping_pass.py's ``grouped_digest``; not expected where this tree
merged a structure of one instance into a larger one).

With ``--unprinted``, an estimate that is not exact (:class:`_Unprinted`): the pass with
every unit after the first of its fingerprint keyed without its print, what a key known
from the instances' bindings would leave of it.

(b) With ``--c-phase``, the 848 case: the C phase (``library.grouped_dae_function``, gcc
on the kernels) in a fresh process with an empty library cache, this tree with and without
``_merge_singletons``, alternating (wall time, and CPU time of the process and its
children: gcc).

The machine is shared (2 cores): the load is printed with every row; read the ratios of
one run.  Writes ``OUT.txt`` and ``OUT.json``.  Not a test.
"""

import argparse
import importlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree's ltdmodel, not an installed one
from benchmarks.reporting import write_results  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "bench_group9"
CASES = {"212-wedge": ("wedge", None, 2), "848-wedge": ("wedge", 840, 8)}


def load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def base_grouping(rev):
    src = subprocess.run(["git", "show", f"{rev}:ltdmodel/compiler/grouping.py"], cwd=ROOT,
                         check=True, capture_output=True, text=True).stdout
    mod = types.ModuleType("base_grouping")
    exec(compile(src, f"{rev}:grouping.py", "exec"), mod.__dict__)  # noqa: S102 - our code
    return mod


def passes(case):
    """The compilation of ``case`` and the arguments its Model gives the grouping pass."""
    from ltdmodel.studies.rigs import build_train

    from ltdmodel.compiler import PASSES, Compilation

    asm = importlib.import_module("ltdmodel.compiler.assemble")
    gear, wagons, locos = CASES[case]
    c = Compilation(build_train(gear, wagons, locomotives=locos))
    for _, run in PASSES:
        run(c)
    kw, real = {}, asm.group_by_type
    asm.group_by_type = lambda **k: kw.update(k)
    try:
        c.model._grouped_builder()
    finally:
        asm.group_by_type = real
    return c, kw


def values(g, seed=1):
    """ode, alg and the Jacobian's nonzeros of ``g`` at a random point, as bytes."""
    import casadi as ca
    import numpy as np

    x, z = ca.MX.sym("x", g.nx), ca.MX.sym("z", g.nz)
    p, t = ca.MX.sym("p", g.np), ca.MX.sym("t")
    f = ca.Function("j", [x, z, p, t], list(g.expressions(x, z, p, t, jacobian=True)))
    rng = np.random.default_rng(seed)
    out = f(rng.standard_normal(g.nx), rng.standard_normal(g.nz), rng.uniform(0.5, 2, g.np), 20.0)
    return b"".join(np.asarray(ca.DM(o).nonzeros(), dtype=float).tobytes() for o in out) + \
        repr(out[2].sparsity().get_triplet()).encode()


def grouping_case(case, rev, repeats):
    from ltdmodel.compiler import grouping
    from tests.compiler.test_grouping_pass import grouped_digest

    at = load()
    _, kw = passes(case)
    mods = {"base": base_grouping(rev), "tree": grouping}
    cpu = {k: [] for k in mods}
    wall = {k: [] for k in mods}
    made = {}
    for rep in range(repeats):
        for code in (("base", "tree") if rep % 2 == 0 else ("tree", "base")):
            w0, c0 = time.perf_counter(), time.process_time()
            g = mods[code].group_by_type(**kw)
            cpu[code].append(time.process_time() - c0)
            wall[code].append(time.perf_counter() - w0)
            if rep == 0:
                made[code] = g
            del g
    b, n = made["base"], made["tree"]
    return {"load_start": at, "load_end": load(), "repeats": repeats,
            "cpu": cpu, "wall": wall,
            "cpu_min": {k: min(v) for k, v in cpu.items()},
            "cpu_median": {k: statistics.median(v) for k, v in cpu.items()},
            "saved_cpu_min_s": min(cpu["base"]) - min(cpu["tree"]),
            "templates": {"base": len(b.groups), "tree": len(n.groups)},
            "same_dae": grouped_digest(b) == grouped_digest(n),
            "same_arithmetic": values(b) == values(n)}


class _Unprinted:
    """For the estimate only (not exact): ``_Structures.key`` with the print of every unit
    after the first of its (level, inputs, outputs, instructions, work size) replaced by
    that fingerprint, the constants read at the first one's positions: what a key known
    without reading the unit's print (ltdmodel.modelling.instances' bindings) would leave
    of the pass, the unit's Function still built."""

    def __init__(self, grouping):
        self.grouping, self.known = grouping, {}

    def __enter__(self):
        cls = self.grouping._Structures
        self.real = real = cls.key
        known = self.known

        def key(structures, level, h, inputs, out):
            fp = (level, len(inputs), h.size1_out(0), h.n_instructions(), h.sz_w())
            if fp in known:
                k, const_k = known[fp]
                return k, [h.instruction_constant(j) for j in const_k], False, None
            found = real(structures, level, h, inputs, out)
            if not found[2]:
                const_k = [j for j in range(h.n_instructions())
                           if h.instruction_id(j) == self.grouping.ca.OP_CONST]
                known[fp] = (found[0], const_k)
            return found

        cls.key = key

    def __exit__(self, *exc):
        self.grouping._Structures.key = self.real


def unprinted_case(case, repeats):
    """The pass of this tree and its estimate without the prints (:class:`_Unprinted`),
    alternating; whether the estimate made the same DAE (here, not in general)."""
    from ltdmodel.compiler import grouping
    from tests.compiler.test_grouping_pass import grouped_digest

    at = load()
    _, kw = passes(case)
    cpu = {"tree": [], "unprinted": []}
    made = {}
    for rep in range(repeats):
        for code in (("tree", "unprinted") if rep % 2 == 0 else ("unprinted", "tree")):
            c0 = time.process_time()
            if code == "tree":
                g = grouping.group_by_type(**kw)
            else:
                with _Unprinted(grouping):
                    g = grouping.group_by_type(**kw)
            cpu[code].append(time.process_time() - c0)
            made.setdefault(code, grouped_digest(g))
            del g
    return {"load_start": at, "load_end": load(), "cpu": cpu,
            "cpu_min": {k: min(v) for k, v in cpu.items()},
            "same_dae": made["tree"] == made["unprinted"]}


def c_child(merge):
    """In this process: the 848 case's cold C phase (the cache: LTDMODEL_CACHE, empty)."""
    from ltdmodel.codegen import library
    from ltdmodel.compiler import grouping

    if not merge:
        grouping._merge_singletons = lambda pending, kinds: None
    c, _ = passes("848-wedge")
    model = c.model
    library.grouped_key(model)
    n = len(model.grouped.groups)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0, c0 = time.perf_counter(), time.process_time()
    library.grouped_dae_function(model)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"templates": n, "wall_s": time.perf_counter() - w0,
            "cpu_s": time.process_time() - c0 + (r1.ru_utime + r1.ru_stime)
            - (r0.ru_utime + r0.ru_stime),
            "kernel_compile_s": library.stats.get("kernel_compile_time")}


def c_phase(rounds):
    rows = []
    for rep in range(rounds):
        for merge in ((True, False) if rep % 2 == 0 else (False, True)):
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, LTDMODEL_CACHE=cache, PYTHONPATH=str(ROOT))
                at = load()
                out = subprocess.run([sys.executable, __file__, "--child-c",
                                      "merge" if merge else "no-merge"], cwd=ROOT, env=env,
                                     check=True, capture_output=True, text=True).stdout
                r = json.loads(out.strip().splitlines()[-1])
                r.update(merge=merge, load=at)
                rows.append(r)
                print(f"  C phase {'merged' if merge else 'not merged'}: {r['templates']} "
                      f"templates, wall {r['wall_s']:.2f} s, CPU (with gcc) {r['cpu_s']:.2f} s"
                      f" (load {at})", flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="main")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=tuple(CASES))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--c-phase", action="store_true")
    ap.add_argument("--c-rounds", type=int, default=2)
    ap.add_argument("--unprinted", action="store_true",
                    help="also estimate the pass with no print per unit (not exact)")
    ap.add_argument("--child-c", choices=("merge", "no-merge"))
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    if args.child_c:
        print(json.dumps(c_child(args.child_c == "merge")))
        return
    rev = subprocess.run(["git", "rev-parse", "--short", args.against], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()
    lines = [f"bench_group9: the grouping pass of {args.against} ({rev}, base) and of this "
             f"tree (HEAD {head} and its work tree), alternating in one process on the same "
             f"passes' results ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; 2 shared"
             " cores; CPU seconds of the process)", ""]
    print("\n".join(lines), flush=True)
    results = {"against": args.against, "base": rev, "head": head, "cases": {}}
    for case in args.cases:
        r = results["cases"][case] = grouping_case(case, rev, args.repeats)
        row = [f"{case}: grouping CPU base {r['cpu_min']['base']:.3f} s (median "
               f"{r['cpu_median']['base']:.3f}), tree {r['cpu_min']['tree']:.3f} s (median "
               f"{r['cpu_median']['tree']:.3f}): {r['saved_cpu_min_s']:.3f} s less, tree/base "
               f"{r['cpu_min']['tree'] / r['cpu_min']['base']:.2f}; templates "
               f"{r['templates']['base']} -> {r['templates']['tree']}; same DAE: "
               f"{'yes' if r['same_dae'] else 'no'}; same arithmetic (ode, alg, Jacobian bit "
               f"for bit): {'yes' if r['same_arithmetic'] else 'NO'} (load {r['load_start']} "
               f"at the start, {r['load_end']} at the end; {r['repeats']} runs of each)"]
        lines += row
        print("\n".join(row), flush=True)
    if args.unprinted:
        for case in args.cases:
            r = results["cases"][case]["unprinted"] = unprinted_case(case, args.repeats)
            row = [f"{case} estimate (not exact): this tree {r['cpu_min']['tree']:.3f} s CPU, "
                   f"without a print per unit {r['cpu_min']['unprinted']:.3f} s "
                   f"({r['cpu_min']['unprinted'] / r['cpu_min']['tree']:.2f}); the same DAE "
                   f"here: {'yes' if r['same_dae'] else 'no'} (load {r['load_start']} at the "
                   f"start, {r['load_end']} at the end)"]
            lines += row
            print("\n".join(row), flush=True)
    if args.c_phase:
        rows = results["c_phase"] = c_phase(args.c_rounds)
        best = {m: min((r for r in rows if r["merge"] == m), key=lambda r: r["wall_s"])
                for m in (True, False)}
        lines.append(
            f"848-wedge cold C phase (fresh process, empty cache, fastest of {args.c_rounds}): "
            f"merged {best[True]['templates']} templates, wall {best[True]['wall_s']:.2f} s, "
            f"CPU with gcc {best[True]['cpu_s']:.2f} s; not merged {best[False]['templates']} "
            f"templates, wall {best[False]['wall_s']:.2f} s, CPU with gcc "
            f"{best[False]['cpu_s']:.2f} s (loads "
            + ", ".join(r["load"] for r in rows) + ")")
        print(lines[-1])
    write_results(args.out, lines, results)


if __name__ == "__main__":
    main()
