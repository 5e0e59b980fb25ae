"""Numbers the docs quote from committed benchmark results are those of the result files
(the docs' rule: generated or test-checked, never retyped)."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: docs/architecture.md "Track positions": table row label -> bench_route_step.json key
ROUTE_ROWS = {
    "former: `s_head - offset`, body force algebraic":
        "DP route, former (s_head - offset, body force algebraic)",
    "own position, body force algebraic": "DP route, own position, body force algebraic",
    "`s_head - offset`, body force explicit": "DP route, s_head - offset, body force explicit",
    "**now: own position, body force explicit**": "DP route",
    "the same consist on level tangent track": "DP level track",
    "full-braking study, 212 vehicles (0-30 s)": "full-braking study 212",
}


def _number(text):
    return float(re.sub(r"[*,]", "", text))


def test_the_route_table_is_that_of_bench_route_step_json():
    """Each row's unknowns, densest column, L+U fill (natural and COLAMD) and cost per
    step in docs/architecture.md are the committed run's."""
    data = json.loads((ROOT / "benchmarks" / "results" / "bench_route_step.json").read_text())
    doc = (ROOT / "docs" / "architecture.md").read_text()
    rows = {}
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and cells[0] in ROUTE_ROWS:
            rows[cells[0]] = cells
    assert set(rows) == set(ROUTE_ROWS)
    for label, key in ROUTE_ROWS.items():
        _, unknowns, densest, fill, ms = rows[label]
        pattern, window = data["patterns"][key], data["windows"][key]
        states, algebraics = (_number(x) for x in unknowns.split("+"))
        assert (states, algebraics) == (pattern["states"], pattern["algebraics"]), label
        assert _number(densest.split()[0]) == pattern["max_per_column"], label
        natural, colamd = re.match(r"([\d,]+) \(([\d,]+)\)", fill).groups()
        assert (_number(natural), _number(colamd)) == (pattern["lu_natural"],
                                                      pattern["lu_colamd"]), label
        assert _number(ms) == pytest.approx(window["ms_per_step"], abs=5e-4), label


def test_the_route_runs_quoted_in_prose_are_the_committed_ones():
    run = json.loads((ROOT / "benchmarks" / "results" / "bench_route_step.json").read_text())[
        "whole_runs"][-1]
    doc = (ROOT / "docs" / "architecture.md").read_text()
    dp, fb = run["dp"], run["full_braking"]
    assert f"took {dp['steps']:,} steps in {dp['wall_s']:.1f} s" in doc
    assert f"**{dp['ms_per_step']:.3f} ms per step against {fb['ms_per_step']:.3f} ms**" in doc
    assert f"a ratio of **{run['ratio']:.2f}**" in doc
    assert f"**{dp['faster_than_real_time']:.1f}x faster than real time**" in doc


def test_the_pipe_thermodynamics_table_is_that_of_the_three_committed_runs():
    """docs/validation.md's isothermal / adiabatic / heat-transfer table: each cell is the
    committed JSON's (the heat-transfer default's is the generated table's file)."""
    res = ROOT / "docs" / "results"
    runs = [json.loads((res / f"pneumatic_brake{tail}.json").read_text())
            for tail in ("_polytropic", "_adiabatic", "")]
    doc = (ROOT / "docs" / "validation.md").read_text()
    rows = {
        "emergency wave": ("emergency", "wave_speed_m_per_s"),
        "service wave, front half": ("full-service", "wave_speed_m_per_s"),
        "full service: distance": ("full-service", "braking_distance_m"),
        "full service: largest force": ("full-service", "max_coupler_force_kN"),
        "emergency: distance": ("emergency", "braking_distance_m"),
        "full service: IDAS steps": ("full-service", "solver_steps"),
        "emergency: IDAS steps": ("emergency", "solver_steps"),
    }
    found = 0
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        for label, (case, key) in rows.items():
            if len(cells) == 4 and cells[0].startswith(label + " ("):
                found += 1
                for cell, run in zip(cells[1:], runs):
                    assert _number(cell) == round(run[case]["pneumatic"][key]), label
    assert found == len(rows)
    assert runs[2]["emergency"]["pneumatic"]["pipe_thermal"] == "heat-transfer"
    assert runs[1]["full-service"]["pneumatic"]["brake_model"] == "pneumatic"


def test_the_wave_variants_quoted_are_the_committed_ones():
    """docs/validation.md's table of wave speeds per variant (benchmarks/wave_variants.py)."""
    data = json.loads((ROOT / "benchmarks" / "results" / "wave_variants.json").read_text())
    doc = (ROOT / "docs" / "validation.md").read_text()
    found = 0
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0] in data:
            found += 1
            r = data[cells[0]]
            assert _number(cells[1]) == round(r["speed_m_per_s"]), cells[0]
            assert _number(cells[2]) == round(r["speed_from_wagon_10_m_per_s"]), cells[0]
    assert found == len(data)


def test_the_pipe_thermal_cost_quoted_is_the_committed_one():
    """docs/validation.md's cost of the heat-transfer law (benchmarks/bench_pipe_thermal.py)."""
    d = json.loads((ROOT / "benchmarks" / "results" / "bench_pipe_thermal.json").read_text())
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    for case in ("full-service", "emergency"):
        iso, ht = d[f"{case}, polytropic"], d[f"{case}, heat-transfer"]
        assert (f"{ht['steps']:,} steps at {ht['cpu_ms_per_step']:.2f} ms against "
                f"{iso['steps']:,} at {iso['cpu_ms_per_step']:.2f} ms") in doc, case
        assert f"**{ht['cpu_s'] / iso['cpu_s']:.2f}x" in doc, case
    assert f"({d['full-service, heat-transfer']['nx']:,} against" in doc


def test_the_build_table_is_that_of_bench_build_json():
    """docs/architecture.md's build by phase is generated from the committed run
    (benchmarks/bench_build.py --write-docs), not typed by hand."""
    import benchmarks.bench_build as bench

    results = json.loads(bench.OUT.with_suffix(".json").read_text())
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render(results).strip()


def test_the_cold_build_block_is_that_of_bench_build_cold_json():
    """docs/architecture.md's cold build ("The cold build") is generated from the
    committed run (benchmarks/bench_build_cold.py --write-docs), not typed by hand."""
    import benchmarks.bench_build_cold as bench

    results = json.loads(bench.OUT.with_suffix(".json").read_text())
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render(results).strip()


def test_the_vector_kernels_block_is_that_of_bench_vector_kernels_json():
    """docs/architecture.md's residual kernels on vectors ("The cold build, continued") is
    generated from the committed run (benchmarks/bench_vector_kernels.py --write-docs)."""
    import benchmarks.bench_vector_kernels as bench

    results = json.loads(bench.OUT.with_suffix(".json").read_text())
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render(results).strip()
    assert all(r["identical_states"] for r in results.values())


def test_the_figures_costs_quoted_are_those_of_bench_outputs_figures_json():
    """The post-processing with and without the figures quoted in docs/architecture.md
    ("The figures' cost") are the committed run's."""
    r = json.loads((ROOT / "benchmarks" / "results" / "bench_outputs_figures.json")
                   .read_text())
    doc = (ROOT / "docs" / "architecture.md").read_text()
    with_figures, without = r["a"]["postprocess_time_s"], r["a_no_plots"]["postprocess_time_s"]
    assert (f"post-processing {with_figures:.2f} s with the figures against {without:.2f} s "
            "without" in " ".join(doc.split()))
    assert f"add {round(100 * (with_figures / without - 1))} %" in doc


def _cost_fragments(bench):
    """The phrases of docs/validation.md's "Cost" paragraph, from bench_pneumatic.json."""
    runs = {(r["study"], r["brake"]): r for r in bench["runs"]}
    summary = {s["study"]: s for s in bench["summary"]}
    out = []
    for study, label in (("full-braking", "full service"), ("emergency-braking", "emergency")):
        cal, pn, s = runs[(study, "calibrated")], runs[(study, "pneumatic")], summary[study]
        out.append(f"{label} {pn['integration_s']:.1f} s against the calibrated brake's "
                   f"{cal['integration_s']:.1f} s, **{s['ratio_to_calibrated']:.2f}x (target "
                   f"3x: {'met' if s['ratio_met'] else 'not met'})**, "
                   f"{s['real_time_factor']:.1f}x faster than real time (target 10x: "
                   f"**{'met' if s['real_time_met'] else 'not met'}**)")
        out.append(f"{label} {s['ratio_to_calibrated_cpu']:.2f}x the calibrated brake's and "
                   f"{pn['real_time_factor_cpu']:.1f}x faster than real time")
    loads = [r[k] for r in bench["runs"] for k in ("load_before", "load_after")]
    out.append(f"at a load of {min(loads):.1f}-{max(loads):.1f} on its 2 cores")
    return out


def test_the_pneumatic_cost_paragraph_is_the_committed_benchmark():
    """docs/validation.md's "Cost" of the pneumatic brake quotes bench_pneumatic.json."""
    bench = json.loads((ROOT / "benchmarks" / "results" / "bench_pneumatic.json").read_text())
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    for fragment in _cost_fragments(bench):
        assert fragment in doc, fragment


def test_the_two_cell_emergency_quoted_is_its_committed_run():
    """The Cost paragraph's emergency with two pipe cells per vehicle (the default before
    one cell) is benchmarks/results/bench_pneumatic_two_cells.json's, the ratio it missed."""
    bench = json.loads((ROOT / "benchmarks" / "results" / "bench_pneumatic_two_cells.json"
                        ).read_text())
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    emergency = _cost_fragments(bench)[2]
    assert "(target 3x: not met)" in emergency and emergency in doc
    assert "a load of 1.2-1.4)" in doc and _cost_fragments(bench)[4].endswith(
        "1.2-1.4 on its 2 cores")


def test_the_isothermal_second_pass_quoted_is_its_committed_run():
    """The isothermal pipe's CPU-time figures of the "Cost" paragraph are those of
    benchmarks/results/bench_pneumatic_isothermal_pass2.json (the run before the default
    became heat-transfer)."""
    bench = json.loads((ROOT / "benchmarks" / "results" / "bench_pneumatic_isothermal_pass2.json"
                        ).read_text())
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    for fragment in _cost_fragments(bench)[1:4:2]:  # the two CPU-time phrases
        assert fragment in doc, fragment


def test_the_pipe_cells_lever_quoted_is_its_committed_run():
    """The one-cell-per-vehicle measurement of the "Cost" paragraph (benchmarks/pipe_cells.py)."""
    runs = json.loads((ROOT / "benchmarks" / "results" / "pipe_cells.json").read_text())["runs"]
    r = {(x["cells_per_vehicle"], x["case"]): x for x in runs}
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    f1, f2 = r[(1, "full-service")], r[(2, "full-service")]
    e1, e2 = r[(1, "emergency")], r[(2, "emergency")]
    assert (f"Table 3's force {f1['max_coupler_force_kN']:,.0f} against "
            f"{f2['max_coupler_force_kN']:,.0f} kN") in doc
    assert (f"{f1['integration_cpu_s']:.1f} against {f2['integration_cpu_s']:.1f} s (full "
            f"service) and {e1['integration_cpu_s']:.1f} against "
            f"{e2['integration_cpu_s']:.1f} s (emergency)") in doc


def test_the_pneumatic_profile_table_is_the_committed_runs():
    """docs/architecture.md section 5's table of where a whole pneumatic run's time goes
    holds the rows benchmarks/bench_pneumatic_profile.py makes from its committed JSON
    (before and after the third pass)."""
    import benchmarks.bench_pneumatic_profile as bench

    doc = (ROOT / "docs" / "architecture.md").read_text()
    for name in ("bench_pneumatic_profile_before", "bench_pneumatic_profile"):
        runs = json.loads((ROOT / "benchmarks" / "results" / f"{name}.json").read_text())
        for row in bench.markdown_rows(runs["runs"]):
            assert row in doc, row


def test_the_own_sensitivity_tables_are_the_committed_benchmark():
    """docs/optimisation.md's tables of issue 26's target are generated from
    benchmarks/results/bench_own_sensitivity.json (bench_own_sensitivity.py --write-docs)."""
    import benchmarks.bench_own_sensitivity as bench

    data = json.loads((ROOT / "benchmarks" / "results" / "bench_own_sensitivity.json"
                       ).read_text())
    doc = (ROOT / "docs" / "optimisation.md").read_text()
    block = doc[doc.index(bench.DOC_BEGIN) + len(bench.DOC_BEGIN):doc.index(bench.DOC_END)]
    assert "dp_2p40p1" in data and set(data) <= {"dp_2p40p1", "dp_2p100p1p100"}
    assert block.strip() == bench.docs_table(data).strip()


def test_the_outputs_regression_block_is_that_of_bench_outputs_a_json():
    """docs/architecture.md's "Measured again" is generated from the committed run
    (benchmarks/bench_outputs.py --write-docs), not typed by hand."""
    import benchmarks.bench_outputs as bench

    results = json.loads(bench.RESULTS_A.read_text())
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN_A) + len(bench.BEGIN_A):doc.index(bench.END_A)]
    assert block.strip() == bench.render_a(results).strip()


def test_the_native_profile_of_a_pneumatic_step_is_the_committed_run():
    """docs/architecture.md section 5's native profile of the emergency's step (its table of
    parts, the phrases quoted, the orderings, the whole runs and the fused program's
    profile) is generated from benchmarks/results/bench_idas_rest.json,
    bench_idas_rest_whole.json, bench_idas_rest_fused.json and bench_idas_rest_ordering.json
    (benchmarks/bench_idas_rest.py --write-docs)."""
    import benchmarks.bench_idas_rest as bench

    d = json.loads(bench.RESULTS.read_text())
    whole = json.loads(bench.RESULTS_WHOLE.read_text())["whole"]
    fused = json.loads(bench.RESULTS_FUSED.read_text())
    orders = json.loads(bench.RESULTS_ORDERING.read_text())
    doc = bench.DOC.read_text()
    assert "### The rest of a step, natively" in doc
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render_docs(d, whole, fused, orders).strip()
    flat = " ".join(block.split())
    for row in (bench.markdown_rows(d["profile"]) + bench.ordering_rows(orders)
                + bench.whole_rows(whole)):
        assert row in block, row
    for fragment in bench.doc_fragments(d):
        assert fragment in flat, fragment


def test_the_state_order_block_is_the_committed_run():
    """docs/architecture.md "The states' order for the sparse LU" is generated from
    benchmarks/results/bench_state_order*.json (bench_state_order.py --write-docs), and
    the whole runs' two orders stopped the train at the same distance (centimetres)."""
    import benchmarks.bench_state_order as bench

    runs = bench.results()
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render_docs(runs).strip()
    rows = runs["bench_state_order"]["rows"]
    for case in {r["case"] for r in rows}:
        distances = [r["braking_distance_m"] for r in rows if r["case"] == case]
        assert max(distances) - min(distances) < 0.05, case


def test_the_pipe_ringing_paragraph_quotes_the_committed_run():
    """docs/architecture.md "Where the emergency's extra steps go" quotes
    benchmarks/results/pipe_ringing.json (benchmarks/pipe_ringing.py), whose two runs fall
    into the two modes of the step count."""
    import benchmarks.pipe_ringing as bench

    d = json.loads((ROOT / "benchmarks" / "results" / "pipe_ringing.json").read_text())
    quiet, ringing = (d["runs"][k]["steps"] for k in ("flatten's order", "LU order"))
    assert ringing > 1.1 * quiet
    flat = " ".join((ROOT / "docs" / "architecture.md").read_text().split())
    for fragment in bench.doc_fragments(d):
        assert fragment in flat, fragment


def test_the_passes_cost_table_is_that_of_bench_grouping_json():
    """docs/architecture.md "The passes' cost per instance" quotes the committed run of
    benchmarks/bench_grouping.py, and that run made the same model with the old passes
    and the new."""
    import benchmarks.bench_grouping as bench

    results = json.loads(bench.OUT.with_suffix(".json").read_text())
    assert all(r["identical"] for r in results.values())
    doc = (ROOT / "docs" / "architecture.md").read_text()
    assert bench.table(results) in doc


def test_the_passes_again_table_is_that_of_passes7_json():
    """docs/architecture.md "The passes again" quotes the committed run of
    benchmarks/bench_passes.py (two rounds against the commit it names), in which both
    trees built the same grouped DAE and flat residual and observable values."""
    import benchmarks.bench_passes as bench

    results = json.loads((ROOT / "benchmarks" / "results" / "passes7.json").read_text())
    assert all(s["same grouped"] and s["same values"] for s in results["summary"].values())
    assert {r["round"] for r in results["rows"]} == {0, 1}
    doc = (ROOT / "docs" / "architecture.md").read_text()
    base = results["against"]
    assert f"the least of two rounds, the\ntree before this work (commit {base}," in doc
    assert bench.table(results) in doc


def test_the_passes_at_848_table_is_that_of_passes9_json():
    """docs/architecture.md "The passes at 848 vehicles, work done twice" quotes the
    committed run of benchmarks/bench_passes.py (three rounds against the commit it names,
    the collector paused and running), in which both trees built the same grouped DAE, the
    same flat residual and observables (their serialisations) and the same values."""
    import benchmarks.bench_passes as bench

    results = json.loads((ROOT / "benchmarks" / "results" / "passes9.json").read_text())
    assert all(s["same grouped"] and s["same values"] and s["same serialisations"]
               for s in results["summary"].values())
    assert {r["round"] for r in results["rows"]} == {0, 1, 2}
    assert {s["collector"] for s in results["summary"].values()} == {"paused", "running"}
    doc = (ROOT / "docs" / "architecture.md").read_text()
    assert (f"the least of three rounds, the tree before this work (commit "
            f"{results['against']}, read from git)") in " ".join(doc.split())
    assert bench.table(results, bench.COMPILE, "compile()'s passes", 3) in doc


def test_the_fused_program_table_is_that_of_bench_fused_json():
    """docs/architecture.md's "The fused program, measured" block is generated from
    benchmarks/results/bench_fused.json (benchmarks/bench_fused.py --write-docs)."""
    import benchmarks.bench_fused as bench

    results = json.loads(bench.JSON.read_text())
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.DOC_BEGIN) + len(bench.DOC_BEGIN):doc.index(bench.DOC_END)]
    assert block.strip() == bench.docs_block(results).strip()


def test_the_848_vehicle_state_order_runs_quoted_are_the_committed_ones():
    """docs/architecture.md's reading of the 848-vehicle run in two state orders quotes
    benchmarks/results/bench_848_order.json."""
    runs = json.loads((ROOT / "benchmarks" / "results" / "bench_848_order.json").read_text())[
        "runs"]
    flat, ordered = runs
    doc = " ".join((ROOT / "docs" / "architecture.md").read_text().split())
    for r in (flat, ordered):
        us = 1e6 * r["integration_s"] / r["steps"]
        assert f"{r['steps']:,} steps at {us:,.0f} us ({r['peak_kN']:,.1f} kN)" in doc \
            or f"{r['steps']:,} at {us:,.0f} us ({r['peak_kN']:,.1f} kN)" in doc, r


def test_the_bdf_order_table_is_the_committed_runs_and_order_two_is_as_accurate():
    """docs/validation.md's "Rerun at BDF order 2": its table is generated from the committed
    runs (benchmarks/bdf_order_accuracy.py --write-docs), each reference run is at 100x the
    studies' tolerances, and what the text concludes holds in them: order 2 is no farther
    from the reference than order 5 by more than 0.25 % of the reference's value."""
    from ltdmodel.components.train.spec import TOLERANCES

    import benchmarks.bdf_order_accuracy as bench

    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render().strip()
    for path in bench.FILES:
        rows = {(r["case"], r["run"]): r for r in json.loads(path.read_text())["rows"]}
        for case in {c for c, _ in rows}:
            ref = rows[(case, "reference")]
            assert ref["options"]["reltol"] == pytest.approx(TOLERANCES["reltol"] / 100)
            o5, o2 = rows[(case, "order 5")], rows[(case, "order 2")]
            assert o2["options"]["max_multistep_order"] == 2
            # order 2 at the studies' settings is the validated run of the pipe law's file
            law = json.loads(path.read_text()).get("pipe_thermal")
            tail = "" if law is None else "_" + law.replace("-", "_")
            done = json.loads((ROOT / "docs" / "results" / f"pneumatic_brake{tail}.json")
                              .read_text())[case]["pneumatic"]
            assert o2["steps"] == done["solver_steps"]
            assert o2["max_coupler_force_kN"] == done["max_coupler_force_kN"]
            for q in ("braking_distance_m", "max_coupler_force_kN", "cylinder_half_spread_s"):
                assert abs(o2["error"][q]) <= abs(o5["error"][q]) + 2.5e-3 * abs(ref[q]), (
                    case, q)


def test_where_the_pneumatic_default_disagrees_quotes_the_committed_runs():
    """docs/validation.md's "Where the default disagrees with the experiment more than the
    calibrated brake": each number from pneumatic_brake*.json, full_braking_lookup_pneumatic
    .json and the paper's Table 3 (studies.full_braking.PAPER)."""
    from ltdmodel.studies.full_braking import PAPER

    res = ROOT / "docs" / "results"
    runs = json.loads((res / "pneumatic_brake.json").read_text())["full-service"]
    iso = json.loads((res / "pneumatic_brake_polytropic.json").read_text())["full-service"]
    lookup = json.loads((res / "full_braking_lookup_pneumatic.json").read_text())
    exp = PAPER["experiment"]
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    start = doc.index("**Where the default disagrees with the experiment")
    text = doc[start:doc.index("What sets the wave", start)]
    pn, cal, ip = runs["pneumatic"], runs["calibrated"], iso["pneumatic"]

    def pct(run, key):
        return f"{100 * (run[key] / exp[key] - 1):+.1f} %".replace("+-", "-")

    F, t, s = "max_coupler_force_kN", "braking_time_s", "braking_distance_m"
    for fragment in (
            f"its largest coupler force, {pn[F]:,.0f} kN, is {pct(pn, F)} from the "
            f"experiment's {exp[F]:,.0f} kN, the calibrated brake's (fitted to this train) "
            f"{pct(cal, F)}, the isothermal gas's {pct(ip, F)}",
            f"its time, {pn[t]:.1f} s, {pct(pn, t)} (calibrated {pct(cal, t)})",
            f"the wagon of the largest force, {pn['max_force_wagon']}, is in the front half",
            f"Its distance, {pn[s]:,.0f} m, is {pct(pn, s)} from the experiment (calibrated "
            f"{pct(cal, s)}, isothermal {pct(ip, s)})",
            f"{lookup[s]:,.0f} m ({pct(lookup, s)}), {lookup[t]:.1f} s, {lookup[F]:,.0f} kN "
            f"({pct(lookup, F)}) at wagon {lookup['max_force_wagon']}",
            f"({pn['wave_speed_m_per_s']:.0f} against {ip['wave_speed_m_per_s']:.0f} m/s"):
        assert fragment in text, fragment
    # how much nearer the calibrated brake's force is, and the service wave against 200 m/s
    gaps = sorted(round(abs(100 * (r[F] / exp[F] - 1)) - abs(100 * (cal[F] / exp[F] - 1)))
                  for r in (pn, ip))
    assert (f"nearer the experiment by {gaps[0]}-{gaps[1]} points" if gaps[0] != gaps[1]
            else f"nearer the experiment by about {gaps[0]} points") in text
    fast = f"{100 * (pn['wave_speed_m_per_s'] / 200 - 1):+.0f} %"
    assert f"{fast} on the issue's reference simulator's 200 m/s" in text
    assert f"The service wave's {fast} is the place" in text


def test_the_laws_emergency_waves_quoted_are_the_committed_runs():
    """docs/validation.md's decision for the heat-transfer law quotes the three laws' emergency
    waves (pneumatic_brake*.json), and by them it validates (250-300 m/s) where the
    isothermal gas does not."""
    res = ROOT / "docs" / "results"
    wave = {law: json.loads((res / f"pneumatic_brake{tail}.json").read_text())["emergency"][
        "pneumatic"]["wave_speed_m_per_s"] for law, tail in (
        ("heat-transfer", ""), ("isothermal", "_polytropic"), ("adiabatic", "_adiabatic"))}
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    assert (f"its emergency wave, {wave['heat-transfer']:.0f} m/s, is inside the 250-300 m/s "
            f"target") in doc
    assert f"where the isothermal gas's {wave['isothermal']:.0f} m/s is not" in doc
    assert f"The adiabatic gas reaches the target too ({wave['adiabatic']:.0f} m/s)" in doc
    assert 250 <= wave["heat-transfer"] <= 300 and 250 <= wave["adiabatic"] <= 300
    assert wave["isothermal"] < 250


def test_the_pneumatic_default_samples_table_is_the_committed_runs():
    """docs/validation.md's "The default of ltd simulate": its table is generated from
    benchmarks/results/pneumatic_default_samples.json, every sample ran with both brakes,
    and the ranges the text quotes hold in it."""
    import benchmarks.pneumatic_default_samples as bench

    data = json.loads(bench.OUT.read_text())
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render(data)
    rows = {(r["consist"], r["brake"]): r for r in data["rows"]}
    assert all(r["status"] == 0 for r in data["rows"])
    memory = [rows[(n, "pneumatic")]["peak_memory_MB"] / rows[(n, "calibrated")]["peak_memory_MB"]
              for n, _ in bench.SAMPLES]
    distance = [abs(rows[(n, "pneumatic")]["distance_m"] / rows[(n, "calibrated")]["distance_m"]
                    - 1) for n, _ in bench.SAMPLES]
    text = " ".join(doc.split())
    assert f"memory {min(memory):.1f}-{max(memory):.1f}x the calibrated brake's" in text
    assert f"distances up to {round(100 * max(distance))} % apart" in text
    # the text's reading against issue 23's targets: freight_30 (now pneumatic) below
    # 300 MB, the 30-minute route above 1.5 GB only with --brake pneumatic
    assert rows[("freight_30", "pneumatic")]["peak_memory_MB"] < 300
    assert rows[("shuohuang_1p1_drive", "calibrated")]["peak_memory_MB"] < 1500
    assert rows[("shuohuang_1p1_drive", "pneumatic")]["peak_memory_MB"] > 1500
    loads = [x for r in data["rows"] for x in r["load"]]
    assert f"at a load of {min(loads):.1f}-{max(loads):.1f} on its 2 cores" in text
    # the consists' brake models by default, as the text says
    from ltdmodel.components.data.consist import load_consist

    model = {n: load_consist(ROOT / "studies" / "consists" / f"{n}.toml").brake_model
             for n, _ in bench.SAMPLES}
    assert model == {"freight_30": "pneumatic", "dp_2p100p1p100": "calibrated",
                     "real_train": "pneumatic", "shuohuang_1p1_drive": "calibrated"}
    # the pinned real train is the table's pneumatic run
    real = json.loads((ROOT / "docs" / "results" / "real_train.json").read_text())
    assert real["brake_model"] == "pneumatic"
    assert real["distance_m"] == pytest.approx(rows[("real_train", "pneumatic")]["distance_m"],
                                               rel=2e-3)


def test_the_instances_table_is_that_of_bench_trainbuild_json():
    """docs/architecture.md "Instances" quotes the committed run of
    benchmarks/bench_trainbuild.py, whose builds made the same model before and after
    (the serialised flat residual and observables of every run)."""
    import benchmarks.bench_trainbuild as bench

    results = json.loads(bench.OUT.with_suffix(".json").read_text())
    assert all(r["same_model"] for r in results["summary"].values())
    doc = (ROOT / "docs" / "architecture.md").read_text()
    assert bench.table(results) in doc


def test_the_summary_pass_before_and_after_quoted_is_the_committed_run():
    """docs/architecture.md "Outputs on demand": case (b)'s peak memory and post-processing
    before and after the summary's chunked pass, from bench_summary_b.json (one run of two
    alternating pairs)."""
    data = json.loads((ROOT / "benchmarks" / "results" / "bench_summary_b.json").read_text())
    doc = " ".join((ROOT / "docs" / "architecture.md").read_text().split())
    (first, before), (first_after, after) = data["runs"]["before"], data["runs"]["after"]
    assert data["summaries_differ"] == []
    assert (f"peaked at **{before['process_peak_MB']:,.0f} MB** with "
            f"{before['postprocess_time_s']:.2f} s of post-processing, now at "
            f"**{after['process_peak_MB']:,.0f} MB** with "
            f"{after['postprocess_time_s']:.2f} s, the same summary") in doc
    assert (f"{before['integration_time_s']:.1f} and {after['integration_time_s']:.1f} s of "
            "integration") in doc
    assert (f"{first['postprocess_time_s']:.2f} s before against "
            f"{first_after['postprocess_time_s']:.2f} s)") in doc


def test_the_summary_alone_quoted_is_the_committed_run():
    """docs/architecture.md "Outputs on demand": the summary alone on saved states before
    and after its chunked pass (least CPU time of three, the first summary's memory) and
    its instructions, from bench_summary_states.json."""
    data = json.loads((ROOT / "benchmarks" / "results" / "bench_summary_states.json")
                      .read_text())
    doc = " ".join((ROOT / "docs" / "architecture.md").read_text().split())
    cpu = {k: min(r["cpu_s"] for r in data[k]["runs"]) for k in ("before", "after")}
    mem = {k: data[k]["runs"][0]["peak_after_MB"] - data[k]["runs"][0]["peak_before_MB"]
           for k in ("before", "after")}
    assert data["summaries_differ"] == []
    assert (f"least CPU time of three **{cpu['before']:.2f} s** before against "
            f"**{cpu['after']:.2f} s**, peak memory **+{mem['before']:,.0f} MB** over the "
            f"states against **+{mem['after']:,.0f} MB**") in doc
    n = data["after"]["instructions"]
    assert (f"{n['the summary' + chr(39) + 's pass']:,} instructions per output time (the "
            f"coupler forces {n['coupler forces']:,}, the energy's powers "
            f"{n['energy powers']:,}, the wheel L/V {n['wheel L/V']:,}, the lateral coupler "
            f"forces {n['lateral coupler forces']:,}") in doc
    assert f"the brake pipes' {n['brake pipes']:,}" in doc


def test_the_second_pneumatic_benchmark_run_quoted_is_its_file():
    """The "Cost" paragraph's second run of bench_pneumatic.py (bench_pneumatic_run2.json)."""
    bench = json.loads((ROOT / "benchmarks" / "results" / "bench_pneumatic_run2.json")
                       .read_text())
    s = {x["study"]: x for x in bench["summary"]}["emergency-braking"]
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    assert (f"`benchmarks/results/bench_pneumatic_run2.json`: {s['ratio_to_calibrated']:.2f}x, "
            f"{s['real_time_factor']:.1f}x real time)") in doc


def test_the_grid_memory_quoted_is_the_committed_run():
    """docs/architecture.md's "What the grid itself costs" (casadi_grid_memory.json): the
    integrator's construction costs about twice the trajectory, as a dense pattern does."""
    rows = json.loads((ROOT / "benchmarks" / "results" / "casadi_grid_memory.json")
                      .read_text())["rows"]
    doc = " ".join((ROOT / "docs" / "architecture.md").read_text().split())
    for r in rows:
        assert f"{r['integrator_n_times_MB']:.0f} MB against" in doc
        assert 1.8 < r["integrator_n_times_MB"] / r["trajectory_MB"] < 2.2
        assert abs(r["dense_pattern_MB"] / r["integrator_n_times_MB"] - 1) < 0.05


def test_one_pipe_cell_at_order_two_quoted_is_its_run():
    """The "Cost" paragraph's lever taken: one pipe cell per vehicle at BDF order 2
    (benchmarks/pipe_cells.py benchmarks/results/pipe_cells_order2.json)."""
    runs = json.loads((ROOT / "benchmarks" / "results" / "pipe_cells_order2.json")
                      .read_text())["runs"]
    d = {(r["cells_per_vehicle"], r["case"]): r for r in runs}
    one, two = d[(1, "emergency")], d[(2, "emergency")]
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    cpu = round(100 * (1 - one["integration_cpu_s"] / two["integration_cpu_s"]))
    force = 100 * (one["max_coupler_force_kN"] / two["max_coupler_force_kN"] - 1)
    assert (f"the emergency's integration {one['integration_s']:.1f} against "
            f"{two['integration_s']:.1f} s on the wall clock, {cpu} % less CPU time, its "
            f"largest force {force:+.1f} %") in doc
    # the one-cell run is the validated emergency at order 2 (the default since)
    done = json.loads((ROOT / "docs" / "results" / "pneumatic_brake.json").read_text())
    assert one["solver_steps"] == done["emergency"]["pneumatic"]["solver_steps"]
    # ... and the benchmark's (the same steps: the same run on another day)
    bench = json.loads((ROOT / "benchmarks" / "results" / "bench_pneumatic.json").read_text())
    runs = {(r["study"], r["brake"]): r for r in bench["runs"]}
    assert runs[("emergency-braking", "pneumatic")]["solver_steps"] == one["solver_steps"]


def _convergence_fragments():
    """docs/architecture.md's "Cells per vehicle" on the brake: one cell per vehicle against
    four (benchmarks/pipe_cells.py, pipe_cells_convergence.json), each the largest
    difference in per cent over the runs it names."""
    data = json.loads((ROOT / "benchmarks" / "results" / "pipe_cells_convergence.json")
                      .read_text())
    assert data["finest_cells_per_vehicle"] == 4
    d = {(r["cells_per_vehicle"], r["case"]): r["minus_finest_percent"] for r in data["runs"]}
    trains = [d[(1, c)] for c in ("full-service", "emergency")]

    def most(keys, runs=trains):
        return f"{max(abs(r[k]) for r in runs for k in keys):.1f} %"

    return {"CONV_DISTANCE": most(["braking_distance_m"]),
            "CONV_FS_FORCE": f"{d[(1, 'full-service')]['max_coupler_force_kN']:+.1f} %",
            "CONV_FS_FORCE_2": f"{d[(2, 'full-service')]['max_coupler_force_kN']:+.2f} %",
            "CONV_EM_FORCE": f"{d[(1, 'emergency')]['max_coupler_force_kN']:+.1f} %",
            "CONV_WAVE": most(["wave_speed_m_per_s"]),
            "CONV_DROP": most(["drop_first_s", "drop_last_s"]),
            "CONV_SPREAD": most(["cylinder_half_spread_s"]),
            "CONV_30CAR": most(list(d[(1, "reference_30car")]), [d[(1, "reference_30car")]])}


def test_one_pipe_cell_against_four_quoted_is_the_convergence_run():
    """One cell per vehicle, the default, against four: the differences docs/architecture.md
    quotes, each inside the ~2 % of a full-service peak; two cells move each figure at most
    0.6 times as far as one cell (first order) but the full-service peak, path-dependent;
    the one-cell runs are the validated ones (docs/results/)."""
    from ltdmodel.components.brakes.pneumatic.system import CELLS_PER_VEHICLE

    import benchmarks.reference_30car as ref

    doc = " ".join((ROOT / "docs" / "architecture.md").read_text().split())
    start = doc.index("On the brake built from it (`PYTHONPATH=. python benchmarks/pipe_cells.py`")
    text = doc[start:doc.index("**The brake built from it**", start)]
    f = _convergence_fragments()
    for key, by in (("CONV_DISTANCE", "distances by at most "),
                    ("CONV_FS_FORCE", "full-service peak force by "),
                    ("CONV_FS_FORCE_2", "force ("),
                    ("CONV_EM_FORCE", "emergency peak by "),
                    ("CONV_WAVE", "waves by at most "),
                    ("CONV_DROP", "last wagon by at most "),
                    ("CONV_SPREAD", "head to tail by at most "),
                    ("CONV_30CAR", "figures by at most ")):
        assert by + f[key] in text, key
    runs = json.loads((ROOT / "benchmarks" / "results" / "pipe_cells_convergence.json")
                      .read_text())["runs"]
    d = {(r["cells_per_vehicle"], r["case"]): r for r in runs}
    for (cells, case), r in d.items():
        assert all(abs(x) < 2.5 for x in r["minus_finest_percent"].values()), (cells, case)
        if cells == 2:
            for k, x in r["minus_finest_percent"].items():
                if (case, k) != ("full-service", "max_coupler_force_kN"):
                    assert abs(x) <= 0.6 * abs(d[(1, case)]["minus_finest_percent"][k]) \
                        + 1e-3, (case, k)
    assert CELLS_PER_VEHICLE == 1
    done = json.loads((ROOT / "docs" / "results" / "pneumatic_brake.json").read_text())
    for case in ("full-service", "emergency"):
        one, pn = d[(1, case)], done[case]["pneumatic"]
        assert (one["solver_steps"], one["max_coupler_force_kN"]) == (
            pn["solver_steps"], pn["max_coupler_force_kN"]), case
    ref30 = json.loads(ref.OUT.read_text())["pneumatic"]
    assert all(d[(1, "reference_30car")][k] == ref30[k] for k in ref.REFERENCE)


def _switch_fragments(data):
    """docs/validation.md "Rerun at one pipe cell per vehicle": each Table 3 and 30-car
    figure's distance from its reference, with one cell and with two
    (benchmarks/results/pipe_cells_switch.json)."""
    import benchmarks.pipe_cells_switch as switch

    def pct(label, run):
        return f"{100 * (data[run][label] / switch.reference(label) - 1):+.1f} %"

    out = []
    for label, name in (("full service: distance (m)", "distance"),
                        ("full service: time (s)", "time"),
                        ("full service: largest force (kN)", "largest force"),
                        ("lookup gears: distance (m)", "distance with the lookup gears"),
                        ("lookup gears: largest force (kN)", "force with the lookup gears"),
                        ("30 cars: spread of cylinder_half_time_s (s)", "30-car spread"),
                        ("30 cars: 10 kPa drop from car 2 to car 30 (s)", "30-car drop")):
        out.append(f"{name} {pct(label, 'one_cell')} (two cells {pct(label, 'two_cells')})")
    return out


def test_what_one_pipe_cell_moved_is_the_committed_files():
    """docs/validation.md "Rerun at one pipe cell per vehicle": the table is generated from
    benchmarks/results/pipe_cells_switch.json, whose one-cell column is today's committed
    results, and the prose's distances from Table 3 and the 30-car reference are its."""
    import benchmarks.pipe_cells_switch as switch

    data = json.loads(switch.OUT.read_text())
    doc = switch.DOC.read_text()
    block = doc[doc.index(switch.BEGIN) + len(switch.BEGIN):doc.index(switch.END)]
    assert block.strip() == switch.render(data)
    assert data["one_cell"] == switch.figures(switch.current)
    text = " ".join(doc.split())
    for fragment in _switch_fragments(data):
        assert fragment in text, fragment
    points = max(abs(100 * (data["one_cell"][k] - data["two_cells"][k]) / switch.reference(k))
                 for k in ("full service: distance (m)", "full service: time (s)",
                           "full service: largest force (kN)", "lookup gears: distance (m)",
                           "lookup gears: largest force (kN)"))
    assert f"agreement with Table 3 moves by at most {points:.1f} points" in text
    nearer = [100 * (abs(data["two_cells"][k] / switch.reference(k) - 1)
                     - abs(data["one_cell"][k] / switch.reference(k) - 1))
              for k in ("30 cars: spread of cylinder_half_time_s (s)",
                        "30 cars: 10 kPa drop from car 2 to car 30 (s)")]
    assert all(0.5 < x < 1.5 for x in nearer) and "about a point nearer" in text
    refs = [{(r["case"], r["run"]): r for r in json.loads(
        (ROOT / "benchmarks" / "results" / f"bdf_order_accuracy{tail}.json").read_text())[
        "rows"]}[("full-service", "reference")]["max_coupler_force_kN"]
        for tail in ("_two_cells", "")]
    assert f"largest force went from {refs[0]:,.1f} to {refs[1]:,.1f} kN" in " ".join(
        text.split())


def _cycle_runs():
    res = ROOT / "docs" / "results"
    return [json.loads((res / f).read_text()) for f in (
        "cycle_braking_wedge.json", "cycle_braking_wedge_pneumatic.json",
        "descent_cycle_braking_wedge.json", "descent_cycle_braking_wedge_pneumatic.json")]


def _cycle_fragments():
    """docs/validation.md "Cycle braking with the pneumatic brake": the prose's numbers from
    the four runs' JSON and bdf_order_energy{,_two_cells}.json."""
    c0, c1, d0, d1 = _cycle_runs()
    drop0, drop1 = c0["pipe_drop_time_s"], c1["pipe_drop_time_s"]
    e = {name: {r["run"]: 100 * r["energy_balance_error"] for r in json.loads(
        (ROOT / "benchmarks" / "results" / f"{name}.json").read_text())["rows"]}
        for name in ("bdf_order_energy", "bdf_order_energy_two_cells")}
    cycle4 = (d1["cycles"][3]["max_buff_kN"], d0["cycles"][3]["max_buff_kN"])
    return [
        f"Its pipe drop reaches the first wagon after {drop1[0]:.1f} s and the last after "
        f"{drop1[-1]:.1f} s (calibrated {drop0[0]:.1f} and {drop0[-1]:.1f} s",
        f"the air brake takes {-c1['energy_MJ']['air_brake']:,.0f} MJ against "
        f"{-c0['energy_MJ']['air_brake']:,.0f} MJ over the 250 s",
        f"(kinetic change {c1['energy_MJ']['kinetic_change']:,.0f} MJ against "
        f"{c0['energy_MJ']['kinetic_change']:,.0f} MJ)",
        f"the air brake takes {-d1['energy_MJ']['air_brake']:,.0f} MJ against "
        f"{-d0['energy_MJ']['air_brake']:,.0f}, the train",
        f"{cycle4[0]:,.0f} against {cycle4[1]:,.0f} kN in cycle 4",
        f"descent took {d1['solver_steps'] / d0['solver_steps']:.1f} times the calibrated "
        f"run's IDAS steps ({d1['solver_steps']:,} against {d0['solver_steps']:,};",
        f"error was {e['bdf_order_energy_two_cells']['order 2']:.3f} % at order 2 against "
        f"{e['bdf_order_energy_two_cells']['order 5']:.3f} % at order 5",
        f"with one cell {e['bdf_order_energy']['order 2']:+.4f} % at order 2 (the table's) "
        f"against {e['bdf_order_energy']['order 5']:+.4f} % at order 5 and "
        f"{e['bdf_order_energy']['reference']:+.5f} % at 100x tighter tolerances"]


def test_the_pneumatic_cycle_prose_quotes_the_committed_runs():
    """The prose of "Cycle braking with the pneumatic brake" quotes the committed runs, and
    its energy balance errors are inside the study's 0.5 % bound."""
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    start = doc.index("### Cycle braking with the pneumatic brake")
    text = doc[start:doc.index("### The pipe's thermodynamics", start)]
    for fragment in _cycle_fragments():
        assert fragment in text, fragment
    _, c1, _, d1 = _cycle_runs()
    assert abs(c1["energy_balance_error"]) < 0.005 and abs(d1["energy_balance_error"]) < 0.005


def _bdf_fragments():
    """docs/validation.md "Rerun at BDF order 2": the full-service peak's distance from the
    reference at 100x tighter tolerances, one cell per vehicle (the table's) and two."""
    def rows(tail):
        path = ROOT / "benchmarks" / "results" / f"bdf_order_accuracy{tail}.json"
        return {(r["case"], r["run"]): r for r in json.loads(path.read_text())["rows"]}

    def above(rs):
        ref = rs[("full-service", "reference")]["max_coupler_force_kN"]
        return [100 * rs[("full-service", o)]["error"]["max_coupler_force_kN"] / ref
                for o in ("order 5", "order 2", "reference order 2")]

    ht, iso = rows(""), rows("_polytropic")
    ht2, iso2 = rows("_two_cells"), rows("_polytropic_two_cells")
    (p5, p2, pr), (i5, i2, _) = above(ht), above(iso)
    (q5, q2, _), (j5, j2, _) = above(ht2), above(iso2)
    e = {o: ht[("full-service", o)]["error"]["max_coupler_force_kN"] for o in ("order 5",
                                                                              "order 2")}
    two = iso2[("full-service", "order 2")]
    return [f"both orders' largest force lies {min(p5, p2):.1f}-{max(p5, p2):.1f} % above the "
            f"reference's ({e['order 2']:+.1f} kN at order 2 against {e['order 5']:+.1f} at "
            f"order 5; the two references, at orders 5 and 2, within {abs(pr):.1f} % of each "
            f"other), with the isothermal pipe within {max(abs(i5), abs(i2)):.1f} % (with two "
            f"cells per vehicle {min(q5, q2):.1f}-{max(q5, q2):.1f} % and "
            f"{max(abs(j5), abs(j2)):.1f} %)",
            f"against {two['max_coupler_force_kN']:,.1f} kN in {two['steps']:,} with the "
            "studies' step"], (ht, iso)


def test_the_bdf_order_prose_quotes_the_committed_runs():
    """The prose under the BDF order table quotes its files, and the distances and the
    cylinders' spreads of the runs at the studies' settings are within 0.1 % of the
    reference's."""
    fragments, files = _bdf_fragments()
    doc = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    for fragment in fragments:
        assert fragment in doc, fragment
    assert "the distances and the cylinders' timings agree to within 0.1 %" in doc
    for rows in files:
        for (case, run), r in rows.items():
            ref = rows[(case, "reference")]
            for q in ("braking_distance_m", "cylinder_half_spread_s"):
                assert abs(r["error"][q]) < 1e-3 * ref[q], (case, run, q)


def test_the_pneumatic_instances_table_is_that_of_pnbind8_json():
    """docs/architecture.md "Instances" quotes the committed run of benchmarks/pnbind8.py
    (the pneumatic brake's components bound to prototypes), whose builds made the same
    model before and after, and the pneumatic models' size against the calibrated."""
    import benchmarks.pnbind8 as bench

    results = json.loads(bench.OUT.with_suffix(".json").read_text())
    assert all(r["summary"]["same_model"] for r in results["cases"].values())
    doc = (ROOT / "docs" / "architecture.md").read_text()
    assert bench.table(results) in doc
    sizes = [r["cold"]["states"] / r["warm"]["calibrated after"][0]["states"]
             for r in results["cases"].values()]
    text = " ".join(doc.split())
    assert f"on a model {min(sizes):.1f}-{max(sizes):.1f} times larger" in text


def test_the_run_memory_block_is_that_of_runmem8_json():
    """docs/architecture.md's "The peak of one run" is generated from
    benchmarks/results/runmem8.json (and the runs of their own, runmem8.EXTRAS): every pair
    of runs gave the same trajectory bit for bit, and freeing the integrator lowered every
    peak."""
    import benchmarks.runmem8 as bench

    results, more = json.loads(bench.OUT.with_suffix(".json").read_text()), bench.extras()
    doc = bench.DOC.read_text()
    block = doc[doc.index(bench.BEGIN) + len(bench.BEGIN):doc.index(bench.END)]
    assert block.strip() == bench.render(results, more).strip()
    for r in results["commands"] + [r for m in more for r in m["commands"]]:
        b, a = r["before"]["phases"], r["after"]["phases"]
        assert a["trajectory_sha256"] == b["trajectory_sha256"] and len(a["trajectory_sha256"]) == 1
        assert a["peak_MB"] < b["peak_MB"]
    # the prose's reading of (b): restarts move the 30-minute calibrated run about as far
    # as one ulp of the first step does, freight_30 pneumatic far beyond it
    seg = {(r["case"], r["segment_intervals"]): r for r in results["segments"]}
    m = min(bench.SEGMENTS)
    moved = {c: seg[(c, m)]["d_distance_m"] / seg[(c, -1)]["d_distance_m"]
             for c in bench.SEGMENT_CASES}
    assert 0.5 < abs(moved["shuohuang_1p1_drive calibrated"]) < 3
    assert abs(moved["freight_30 pneumatic"]) > 10
    assert all(seg[(c, m)]["run_peak_MB"] < seg[(c, 0)]["run_peak_MB"]
               for c in bench.SEGMENT_CASES)
