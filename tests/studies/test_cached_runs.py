"""``ltd run`` through the whole-model cache: the second run of a study loads its build
and prints the JSON of the first, but for the run times."""

import json

import pytest

from ltdmodel.cli.ltd import main
from ltdmodel.codegen import model_cache

#: keys that are times or memory of the run, not its result
TIMES = {"compile_time_s", "wall_time_s", "build_time_s", "integration_time_s",
         "postprocess_time_s", "total_time_s", "peak_memory_MB"}


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow
@pytest.mark.parametrize("study", ["full-braking", "emergency-braking"])
def test_a_warm_run_prints_the_result_of_a_fresh_build(study, codegen_cache, capsys):
    argv = ["run", study, "--wagons", "4", "--json", "--no-plots"]
    hits, saves = model_cache.stats["hits"], model_cache.stats["saves"]
    fresh = run_json(capsys, argv)
    assert (model_cache.stats["hits"], model_cache.stats["saves"]) == (hits, saves + 1)
    warm = run_json(capsys, argv)
    assert model_cache.stats["hits"] == hits + 1
    assert fresh["n_vehicles"] == 6  # two locomotives and the four wagons
    assert {k: v for k, v in warm.items() if k not in TIMES} == \
        {k: v for k, v in fresh.items() if k not in TIMES}
