"""The diagnosis on data the model did not make: no false cause on bags with no effect.

Eight bags of the small coach (:data:`~tests.diagnosis.open_world.NO_EFFECT`), each measured in
its own realistic world (``config/synth.yaml`` ``world:`` -- manufacturing scatter, the finer
truth body, another road realisation with moved obstacles and another speed, sensor
installation, DAQ skew and anti-alias filter) with **no** hidden effect, are diagnosed as the
CLI does (bundled config: the model-form budget on) with their truth files moved aside. The
open-world acceptance asks for ``none`` on at least 95 % of such bags: at most one false cause
(``cause`` or ``ambiguous``) over the eight, asserted here. ``unexplained`` is not a cause
(it says the discrepancy exceeds the budget and names nothing), but it is reported.

The bags share their test (track, speed, duration), so the nominal run and the budget's
ensemble are the same simulations for all of them: two spawned processes (the CI machine's two
cores) each diagnose four bags and simulate the ensemble once. The rest of the realistic suite
(in-family effects at two magnitudes, effects outside every family, interval coverage) is
``benchmarks/open_world.py``, with its figures in the README.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from tests.diagnosis.open_world import NO_EFFECT, Case, false_cause, run_case

pytestmark = pytest.mark.slow

MAX_FALSE_CAUSES = 1


def _diagnose_all(cases: tuple[Case, ...], root: str) -> list[dict[str, Any]]:
    return [run_case(c, root) for c in cases]


@pytest.fixture(scope="module")
def no_effect_diagnoses(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    root = str(tmp_path_factory.mktemp("open_world"))
    halves = (NO_EFFECT[0::2], NO_EFFECT[1::2])
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        done = [ex.submit(_diagnose_all, h, str(Path(root) / str(i)))
                for i, h in enumerate(halves)]
        results = [d for f in done for d in f.result()]
    return {c.id: d for c, d in zip((*halves[0], *halves[1]), results, strict=True)}


def test_at_most_one_false_cause_over_eight_no_effect_bags(
        no_effect_diagnoses: dict[str, dict[str, Any]]) -> None:
    assert len(no_effect_diagnoses) == len(NO_EFFECT) >= 8
    answers = {k: (d["outcome"]["kind"], d["cause"]) for k, d in no_effect_diagnoses.items()}
    wrong = [k for k, d in no_effect_diagnoses.items() if false_cause(d)]
    assert len(wrong) <= MAX_FALSE_CAUSES, answers
    for d in no_effect_diagnoses.values():
        # the realistic world really differed from the model, and the budget was used
        assert d["truth"]["world"]["fidelity"] == "realistic"
        assert d["budget"] is not None and d["budget"]["centred"] is True
        assert d["budget"]["loo_rss_per_cell"] is not None
        # no instrument fault where there is none (bump stops and lifting tyres are physics)
        assert d["data_quality"]["faults"] == [], d["data_quality"]
        assert d["outcome"]["reason"]
