"""Rainflow counting: ASTM E1049-85 example, peers (rainflow, fatpack), residue policies."""

from __future__ import annotations

from collections import Counter

import fatpack
import numpy as np
import pytest
import rainflow as rainflow_pkg
from hypothesis import given, settings
from hypothesis import strategies as st

from coach_rig_ros.signals.damage import SNCurve, miner_sum
from coach_rig_ros.signals.rainflow import (
    Cycles,
    RainflowError,
    pseudo_damage,
    rainflow,
    turning_points,
)

ASTM = np.array([-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0])


def table(c: Cycles) -> Counter[tuple[float, float]]:
    a = c.aggregate()
    return Counter({(float(r), float(m)): float(n)
                    for r, m, n in zip(a.ranges, a.means, a.counts, strict=True)})


def test_astm_e1049_example_whole_table() -> None:
    # ASTM E1049-85 Fig. 6 / Table: range -> cycles, with the mean of each counted range
    c = rainflow(ASTM)
    assert table(c) == Counter({
        (3.0, -0.5): 0.5,
        (4.0, -1.0): 0.5, (4.0, 1.0): 1.0,
        (6.0, 1.0): 0.5,
        (8.0, 0.0): 0.5, (8.0, 1.0): 0.5,
        (9.0, 0.5): 0.5,
    })
    by_range: Counter[float] = Counter()
    for r, n in zip(c.ranges, c.counts, strict=True):
        by_range[float(r)] += float(n)
    assert by_range == Counter({3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5})
    # counting order of the standard's procedure
    assert c.ranges.tolist() == [3.0, 4.0, 4.0, 8.0, 9.0, 8.0, 6.0]
    assert c.counts.tolist() == [0.5, 0.5, 1.0, 0.5, 0.5, 0.5, 0.5]


def test_astm_e1049_repeating_history() -> None:
    # ASTM E1049-85 5.4.5 (Fig. 7): the same history taken as repeating, full cycles only
    c = rainflow(ASTM, residue="repeat")
    assert table(c) == Counter({(3.0, -0.5): 1.0, (4.0, 1.0): 1.0, (7.0, 0.5): 1.0,
                                (9.0, 0.5): 1.0})


def test_turning_points_plateaus_and_slopes() -> None:
    x = np.array([0.0, 1.0, 2.0, 2.0, 2.0, 1.0, 1.0, -1.0, 0.0, 0.5, 0.5])
    assert turning_points(x).tolist() == [0.0, 2.0, -1.0, 0.5]
    assert turning_points(np.full(5, 3.0)).tolist() == [3.0]
    assert turning_points(np.array([1.0])).tolist() == [1.0]
    assert turning_points(np.array([], dtype=float)).size == 0
    assert len(rainflow(np.full(5, 3.0))) == 0


def test_errors_name_the_channel() -> None:
    with pytest.raises(RainflowError, match=r"ACFNHX: non-finite sample at index 2"):
        rainflow(np.array([0.0, 1.0, np.nan, 2.0]), name="ACFNHX")
    with pytest.raises(RainflowError, match="unknown residue policy 'x'"):
        rainflow(ASTM, residue="x")  # type: ignore[arg-type]
    with pytest.raises(RainflowError, match="1-D"):
        rainflow(np.zeros((3, 2)))


def _pkg_table(x: np.ndarray) -> Counter[tuple[float, float]]:
    out: Counter[tuple[float, float]] = Counter()
    for r, m, n, _i, _j in rainflow_pkg.extract_cycles(x):
        if r > 0:  # the package reports a constant signal as one zero-range half cycle
            out[(float(r), float(m))] += float(n)
    return out


@settings(max_examples=150, deadline=None)
@given(st.lists(st.integers(-5, 5), min_size=0, max_size=60))
def test_half_policy_matches_rainflow_package_with_ties(vals: list[int]) -> None:
    x = np.asarray(vals, dtype=float)
    if x.size < 2:
        return
    assert table(rainflow(x)) == _pkg_table(x)


def test_half_policy_matches_rainflow_package_random_floats() -> None:
    rng = np.random.default_rng(5)
    x = np.cumsum(rng.standard_normal(20_000))
    ours = rainflow(x)
    ref = list(rainflow_pkg.extract_cycles(x))
    assert len(ours) == len(ref)
    np.testing.assert_array_equal(ours.ranges, [c[0] for c in ref])
    np.testing.assert_array_equal(ours.means, [c[1] for c in ref])
    np.testing.assert_array_equal(ours.counts, [c[2] for c in ref])


def _fatpack_cycles(tp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cyc, res = fatpack.find_rainflow_cycles(tp)
    full = np.abs(cyc[:, 1] - cyc[:, 0]) if cyc.ndim == 2 else np.empty(0)
    return full, res


def test_half_policy_matches_fatpack_four_point_plus_half_residue() -> None:
    rng = np.random.default_rng(6)
    for _ in range(20):
        x = rng.standard_normal(int(rng.integers(10, 3000)))
        c = rainflow(x)
        full, res = _fatpack_cycles(turning_points(x))
        np.testing.assert_allclose(np.sort(c.ranges[c.counts == 1.0]), np.sort(full),
                                   rtol=0, atol=0)
        np.testing.assert_allclose(np.sort(c.ranges[c.counts == 0.5]),
                                   np.sort(np.abs(np.diff(res))), rtol=0, atol=0)


def test_repeat_policy_matches_fatpack_residue_concatenation() -> None:
    # fatpack closes the residue by concatenating it with itself (find_rainflow_ranges); its
    # junction rule is only unambiguous when the history ends where it starts.
    rng = np.random.default_rng(7)
    for _ in range(30):
        x = rng.standard_normal(int(rng.integers(10, 3000)))
        x[-1] = x[0]
        full, res = _fatpack_cycles(turning_points(x))
        full2, _ = _fatpack_cycles(fatpack.concatenate_reversals(res, res))
        c = rainflow(x, residue="repeat")
        assert np.all(c.counts == 1.0)
        np.testing.assert_allclose(np.sort(c.ranges), np.sort(np.concatenate([full, full2])),
                                   rtol=0, atol=1e-15)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.integers(-4, 4), min_size=2, max_size=40))
def test_repeat_policy_is_one_period_of_the_repeated_history(vals: list[int]) -> None:
    # independent of fatpack: counting 3 periods minus counting 2 periods (ASTM 5.4.4) leaves
    # exactly the cycles of one period of the steady repeating load
    x = np.asarray(vals, dtype=float)
    diff = table(rainflow(np.tile(x, 3)))
    diff.subtract(table(rainflow(np.tile(x, 2))))
    diff = Counter({k: v for k, v in diff.items() if v != 0})
    assert diff == table(rainflow(x, residue="repeat"))


def test_residue_policies_differ_exactly_in_the_residue() -> None:
    rng = np.random.default_rng(8)
    x = rng.standard_normal(5000)
    half = rainflow(x, residue="half")
    rep = rainflow(x, residue="repeat")
    full_half = Counter(half.ranges[half.counts == 1.0].tolist())
    full_rep = Counter(rep.ranges.tolist())
    # every closed cycle of the history is in both
    assert not (full_half - full_rep)
    # what "repeat" adds closes the residue: its extra cycles number half the residue ranges
    # (rounded down) and contain the overall range
    extra = full_rep - full_half
    n_res = int(np.sum(half.counts == 0.5))
    assert sum(extra.values()) == n_res // 2
    assert max(extra) == pytest.approx(x.max() - x.min(), rel=0, abs=0)
    # a history that starts and ends at its largest extreme has no open residue beyond the
    # two halves of its overall range: both policies give the same table there
    y = np.array([5.0, -1.0, 3.0, -4.0, 4.0, -2.0, 1.0, -3.0, 5.0])
    assert table(rainflow(y, residue="repeat")) == table(rainflow(y, residue="half"))
    # ... and differ on the ASTM history, which does not
    assert table(rainflow(ASTM, residue="repeat")) != table(rainflow(ASTM, residue="half"))


@pytest.mark.parametrize("residue", ["half", "repeat"])
@pytest.mark.parametrize("knee", [None, 0.8])
def test_fused_pseudo_damage_equals_cycles_plus_miner(residue: str, knee: float | None) -> None:
    rng = np.random.default_rng(9)
    x = np.cumsum(rng.standard_normal(50_000)) * 0.1
    curve = SNCurve(beta=6.0, knee_range=knee)
    c = rainflow(x, residue=residue)  # type: ignore[arg-type]
    ref = float(np.sum(c.counts * np.where(
        (knee is not None) & (c.ranges < (knee or 0.0)),
        (knee or 1.0) ** 6 * (c.ranges / (knee or 1.0)) ** 11, c.ranges ** 6)))
    assert miner_sum(c.ranges, c.counts, curve) == pytest.approx(ref, rel=1e-12)
    assert pseudo_damage(x, curve, residue) == pytest.approx(ref, rel=1e-12)  # type: ignore[arg-type]
