"""CCF, full-factorial and Latin-hypercube designs; coding to and from physical units."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from coach_rig_ros.diagnosis.doe import (
    RESV_GENERATORS,
    DOEError,
    Factor,
    ccf,
    ccf_run_count,
    full_factorial,
    latin_hypercube,
    resv_fraction,
    to_coded,
    to_physical,
)
from coach_rig_ros.diagnosis.response_surface import model_matrix, n_terms


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5])
def test_ccf_run_count_and_point_types(k: int) -> None:
    d = ccf(k, n_center=2)
    corners = 0 if k == 1 else 2 ** k
    assert d.n_runs == corners + 2 * k + 2 == ccf_run_count(k, 2)
    assert d.count("factorial") == corners
    assert d.count("axial") == 2 * k
    assert d.count("centre") == 2
    c = d.coded
    fac = c[np.array(d.point_types) == "factorial"]
    assert np.all(np.abs(fac) == 1.0)
    assert len({tuple(r) for r in fac}) == corners          # all distinct corners
    ax = c[np.array(d.point_types) == "axial"]
    assert np.all(np.sum(ax != 0, axis=1) == 1) and np.all(np.abs(ax).sum(axis=1) == 1.0)
    assert {tuple(r) for r in ax} == {tuple(s * e) for e in np.eye(k) for s in (-1.0, 1.0)}
    assert np.all(c[np.array(d.point_types) == "centre"] == 0.0)
    assert np.all(np.abs(c) <= 1.0)                          # face-centred: inside the box
    # a CCF estimates the full quadratic model
    assert np.linalg.matrix_rank(model_matrix(c)) == n_terms(k)


def test_ccf_order_is_deterministic_yates() -> None:
    d = ccf(2)
    assert d.coded.tolist() == [[-1, -1], [1, -1], [-1, 1], [1, 1],
                                [-1, 0], [1, 0], [0, -1], [0, 1], [0, 0]]
    assert np.array_equal(ccf(3).coded, ccf(3).coded)


@pytest.mark.parametrize("k", sorted(RESV_GENERATORS))
def test_resv_fraction_has_resolution_five(k: int) -> None:
    f = resv_fraction(k)
    assert f.shape == (2 ** (k - len(RESV_GENERATORS[k])), k)
    assert len({tuple(r) for r in f}) == f.shape[0]
    # resolution >= V: no word of length <= 4 in the defining relation, i.e. every product of
    # 1..4 distinct columns is balanced (mean 0)
    for order in range(1, 5):
        for cols in itertools.combinations(range(k), order):
            assert abs(np.prod(f[:, list(cols)], axis=1).mean()) < 1e-12, cols


def test_ccf_resv_estimates_quadratic_with_fewer_runs() -> None:
    d = ccf(5, fraction="resv")
    assert d.kind == "ccf-resv" and d.n_runs == 16 + 10 + 1 == ccf_run_count(5, 1, "resv")
    assert np.linalg.matrix_rank(model_matrix(d.coded)) == n_terms(5)
    with pytest.raises(DOEError, match="k >= 5"):
        ccf(4, fraction="resv")


def test_coding_linear_and_log_round_trip() -> None:
    lin = Factor("range", 100.0, 300.0)
    log = Factor("ratio", 0.01, 0.16, "log")
    assert lin.centre == pytest.approx(200.0)
    assert log.centre == pytest.approx(0.04)                  # geometric mean
    assert float(log.to_coded(0.16)) == pytest.approx(1.0)
    assert float(log.to_coded(0.02)) == pytest.approx(-0.5)
    x = np.array([[150.0, 0.03], [300.0, 0.01]])
    assert np.allclose(to_physical((lin, log), to_coded((lin, log), x)), x)
    # dx/dc matches a finite difference
    for f in (lin, log):
        c, h = 0.3, 1e-6
        fd = (f.to_physical(c + h) - f.to_physical(c - h)) / (2 * h)
        assert float(f.dphysical_dcoded(c)) == pytest.approx(float(fd), rel=1e-6)


def test_physical_design_of_thesis_table_1() -> None:
    """Thesis table 1: DAMP_RATIO 1/8/15 %, DAMP_RANGE 100/200/300 Hz."""
    d = ccf([Factor("DAMP_RATIO", 0.01, 0.15), Factor("DAMP_RANGE", 100.0, 300.0)])
    phys = d.physical
    assert sorted(set(np.round(phys[:, 0], 6))) == [0.01, 0.08, 0.15]
    assert sorted(set(np.round(phys[:, 1], 6))) == [100.0, 200.0, 300.0]
    assert d.runs()[-1] == pytest.approx({"DAMP_RATIO": 0.08, "DAMP_RANGE": 200.0})


def test_full_factorial() -> None:
    d = full_factorial(3, levels=3)
    assert d.n_runs == 27
    assert d.coded[:3, 0].tolist() == [-1.0, 0.0, 1.0]       # factor 1 fastest
    assert len({tuple(r) for r in d.coded}) == 27
    assert full_factorial(2, levels=[2, 4]).n_runs == 8


def test_latin_hypercube_stratified_and_seeded() -> None:
    n = 20
    d = latin_hypercube(4, n, seed=3)
    u = (d.coded + 1.0) / 2.0
    for j in range(4):
        assert sorted(np.floor(u[:, j] * n).astype(int).tolist()) == list(range(n))
    assert np.array_equal(d.coded, latin_hypercube(4, n, seed=3).coded)
    assert not np.array_equal(d.coded, latin_hypercube(4, n, seed=4).coded)


def test_bad_factors_are_rejected() -> None:
    with pytest.raises(DOEError, match=r"'z'.*low < high"):
        Factor("z", 1.0, 1.0)
    with pytest.raises(DOEError, match=r"'z'.*log scale needs low > 0"):
        Factor("z", 0.0, 1.0, "log")
    with pytest.raises(DOEError, match="duplicate factor names"):
        ccf([Factor("a", 0, 1), Factor("a", 0, 2)])
    with pytest.raises(DOEError, match="unknown key"):
        Factor.from_dict({"name": "a", "low": 0, "high": 1, "scal": "log"})


def test_integer_factor_rounds_and_round_trips() -> None:
    n = Factor("n_modes", 60, 240, "log", integer=True)
    assert float(n.to_physical(0.0)) == 120.0                 # geometric mean, an integer
    assert float(n.to_physical(0.01)) == 121.0                # rounded: a realisable count
    assert float(n.to_physical(n.to_coded(97.0))) == 97.0
    assert float(n.dphysical_dcoded(0.0)) == pytest.approx(120 * np.log(10) * np.log10(2))
    assert Factor.from_dict(n.to_dict()) == n and n.to_dict()["integer"] is True
    assert "integer" not in Factor("a", 0, 1).to_dict()
    with pytest.raises(DOEError, match="integer bounds"):
        Factor("n", 1.5, 10, integer=True)
