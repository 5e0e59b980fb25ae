"""Issue 22's 30-car comparison (benchmarks/reference_30car.py, docs/validation.md "The
issue's 30-car comparison with a fluid-dynamics simulator"): the pipe's flow holds the tail
of the pneumatic brake back where the calibrated brake's tail follows its head, and the
docs' table and numbers are those of the committed run."""

import json
from pathlib import Path

import numpy as np

import benchmarks.reference_30car as ref

ROOT = Path(__file__).parents[2]


def test_the_pneumatic_pipes_flow_holds_the_tail_back_and_the_calibrated_one_does_not():
    t0 = ref.TRAIN["t_brake_s"]
    at = {}
    for brake in ("calibrated", "pneumatic"):
        train = ref.build(brake)
        assert abs(train.length - ref.TRAIN["length_m"]) < 1e-9
        _, res, _ = ref.run_braking(train, t_end=t0 + 10.0, dt=0.05)
        head, tail = ref.pipe(train, res, brake)
        at[brake] = head[-1] / 1e3, tail[-1] / 1e3
    (ch, ct), (ph, pt) = at["calibrated"], at["pneumatic"]
    charged, target = ref.TRAIN["charged_Pa"] / 1e3, (ref.TRAIN["charged_Pa"]
                                                      - ref.TRAIN["reduction_Pa"]) / 1e3
    assert abs(ct - ch) < 1.0 and abs(ch - target) < 1.0  # everywhere reduced after 10 s
    assert pt > ph + 30.0  # the tail lags the head by tens of kPa
    assert target < ph < pt < charged


def test_the_table_and_the_numbers_of_the_docs_are_the_committed_run():
    results = json.loads(ref.OUT.read_text())
    doc = ref.DOC.read_text()
    block = doc[doc.index(ref.BEGIN) + len(ref.BEGIN):doc.index(ref.END)]
    assert block.strip() == ref.render(results)
    assert results["train"] == ref.TRAIN and results["reference"] == ref.REFERENCE
    text = " ".join(doc.split())
    pn, cal, r = results["pneumatic"], results["calibrated"], ref.REFERENCE
    gap = pn["tail_pipe_at_10s_kPa"] - pn["head_pipe_at_10s_kPa"]
    loco = ref.cat.builtin_catalogue().vehicles["HXD1"].length
    between = 28 * (ref.TRAIN["length_m"] - loco) / ref.TRAIN["wagons"]  # m: car 2 to car 30
    for fragment in (
            f"the tail {gap:.0f} kPa above the head 10 s after the command",
            f"its tail lags less ({pn['tail_pipe_at_10s_kPa']:.0f} against "
            f"{r['tail_pipe_at_10s_kPa']:.0f} kPa at 10 s, settled after "
            f"{pn['tail_settled_s']:.0f} against about {r['tail_settled_s']:.0f} s, a spread "
            f"of {pn['cylinder_half_spread_s']:.1f} against {r['cylinder_half_spread_s']} s)",
            f"({pn['head_pipe_at_10s_kPa']:.0f} against {r['head_pipe_at_10s_kPa']:.0f} kPa "
            "at 10 s",
            f"faster ({pn['drop_car2_to_car30_s']:.1f} against "
            f"{r['drop_car2_to_car30_s']} s; about "
            f"{round(between / pn['drop_car2_to_car30_s'], -1):.0f} m/s over the "
            f"{between:.0f} m",
            f"({cal['cylinder_half_spread_s']:.1f} s here)"):
        assert fragment in text, fragment
    assert np.isclose(pn["length_m"], ref.TRAIN["length_m"])
