"""Road: ISO 8608 PSD per class, left/right coherence, obstacles, grid lookup, config."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import signal, special

from coach_rig_ros.config import ConfigError
from coach_rig_ros.vehicle import road

DS = 0.05


def _plain(iso_class: str, seed: int, length: float = 2000.0, dy: float = 0.5,
           coherence: road.Coherence | None = None) -> road.Track:
    cfg = road.TrackConfig(name="t", sections=(road.Section(length=length, iso_class=iso_class),),
                           ds=DS, dy=dy, width=2.0, seed=seed,
                           coherence=coherence or road.Coherence())
    return road.build_track(cfg)


def _third_octave_fit(f: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """(slope, Gd(n0) with the slope fixed at -2) from 1/3-octave band means over the ISO band."""
    lo, hi = road.ISO_BAND
    edges = lo * 2.0 ** (np.arange(0, 40) / 3.0)
    edges = edges[edges <= hi * 1.0001]
    nc, pc = [], []
    for a, b in itertools.pairwise(edges):
        m = (f >= a) & (f < b)
        if m.any():
            nc.append(np.sqrt(a * b))
            pc.append(p[m].mean())
    x = np.log10(np.array(nc) / road.N0)
    ly = np.log10(np.array(pc))
    slope = np.polyfit(x, ly, 1)[0]
    gd = 10.0 ** np.mean(ly + 2.0 * x)
    return float(slope), float(gd)


def test_class_values_are_iso_geometric_means() -> None:
    assert road.ISO8608_GD_N0["A"] == pytest.approx(16e-6)
    assert road.ISO8608_GD_N0["C"] == pytest.approx(256e-6)
    assert road.ISO8608_GD_N0["H"] == pytest.approx(262144e-6)
    assert road.iso8608_psd(0.2, 1.0) == pytest.approx(0.25)


@pytest.mark.parametrize("iso_class", ["A", "C", "D", "F", "H"])
def test_profile_psd_matches_iso8608_class(iso_class: str) -> None:
    total = None
    seeds = (11, 12, 13, 14)
    for seed in seeds:
        z = _plain(iso_class, seed + ord(iso_class)).grid.z
        f, p = signal.welch(z, fs=1.0 / DS, nperseg=2**13, axis=0)
        total = p.mean(axis=1) if total is None else total + p.mean(axis=1)
    slope, gd = _third_octave_fit(f, total / len(seeds))
    assert slope == pytest.approx(-2.0, abs=0.1)
    assert gd == pytest.approx(road.ISO8608_GD_N0[iso_class], rel=0.10)


def _coherency(model: road.Coherence) -> tuple[np.ndarray, np.ndarray]:
    pxy = pxx = pyy = 0.0
    for seed in range(3):
        z = _plain("C", 100 + seed, coherence=model).grid.z  # lanes y = -1, -0.5, ..., 1
        a, b = z[:, 0], z[:, -1]
        f, cxy = signal.csd(a, b, fs=1.0 / DS, nperseg=2**11)
        pxy = pxy + cxy
        pxx = pxx + signal.welch(a, fs=1.0 / DS, nperseg=2**11)[1]
        pyy = pyy + signal.welch(b, fs=1.0 / DS, nperseg=2**11)[1]
    return f, np.real(pxy) / np.sqrt(pxx * pyy)


@pytest.mark.parametrize("model", [road.Coherence("isotropic"),
                                   road.Coherence("exponential", alpha=4.0),
                                   road.Coherence("independent"), road.Coherence("full")])
def test_left_right_coherence_as_configured(model: road.Coherence) -> None:
    f, coh = _coherency(model)
    for fc in (0.03, 0.06, 0.12, 0.25, 0.5, 1.0, 2.0):
        m = (f > fc / 1.3) & (f < fc * 1.3)
        expected = model.gamma(f[m], 2.0).mean()
        assert coh[m].mean() == pytest.approx(expected, abs=0.1), fc


def test_isotropic_coherence_closed_form() -> None:
    coh = road.Coherence("isotropic")
    x = 2 * np.pi * 0.1 * 2.0
    from scipy.special import k1
    assert coh.gamma(0.1, 2.0) == pytest.approx(x * k1(x))
    assert coh.gamma(0.0, 2.0) == pytest.approx(1.0)
    assert coh.gamma(0.3, 0.0) == pytest.approx(1.0)
    assert 0 < coh.gamma(0.5, 2.05) < 0.05


def test_generation_is_seeded() -> None:
    a = _plain("C", 5, length=200.0).grid.z
    b = _plain("C", 5, length=200.0).grid.z
    c = _plain("C", 6, length=200.0).grid.z
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def _flat_with(*obstacles: road.Obstacle, length: float = 20.0) -> road.Track:
    cfg = road.TrackConfig(name="ob", sections=(road.Section(length=length,
                                                              obstacles=tuple(obstacles)),),
                           ds=0.005, dy=0.05, width=3.0, seed=1)
    return road.build_track(cfg)


def test_bump_and_cleat_shapes() -> None:
    g = _flat_with(road.Bump(at=5.0, length=0.4, height=0.03),
                   road.Bump(at=10.0, length=0.2, height=0.02, shape="trapezoid", ramp=0.05,
                             y_min=0.0)).grid
    assert g.height(5.2, 0.0) == pytest.approx(0.03)
    assert g.height(5.1, 0.0) == pytest.approx(0.015)
    assert g.height(4.9, 0.0) == 0.0
    assert g.height(10.1, 1.0) == pytest.approx(0.02)
    assert g.height(10.025, 1.0) == pytest.approx(0.01)
    assert g.height(10.1, -1.0) == 0.0  # one-sided


def test_pothole_and_washboard() -> None:
    g = _flat_with(road.Pothole(at=3.0, y=-1.0, length=0.6, width=0.5, depth=0.05),
                   road.Pothole(at=6.0, y=1.0, length=0.6, width=0.5, depth=0.05, shape="flat"),
                   road.Washboard(at=10.0, length=5.0, wavelength=1.0, amplitude=0.004)).grid
    assert g.height(3.3, -1.0) == pytest.approx(-0.05)
    assert g.height(3.3, 1.0) == 0.0
    assert g.height(6.05, 1.1) == pytest.approx(-0.05)
    s = np.arange(10.0, 15.0, 0.005)
    w = g.height(s, 0.0)
    assert w.max() == pytest.approx(0.004, rel=1e-3)
    assert abs(w.mean()) < 1e-4


def test_pave_blocks() -> None:
    ob = road.Pave(block_length=0.2, block_width=0.15, height_std=0.01, joint_width=0.02,
                   joint_depth=0.01)
    g = _flat_with(ob, length=40.0).grid
    z = g.z
    # block tops: sample block centres
    s_c = np.arange(0.1, 39.9, 0.2)
    tops = g.height(s_c[::2], 0.075 - g.y0 % 0.15)
    assert np.std(tops) == pytest.approx(0.01, rel=0.25)
    assert np.abs(z).max() <= 2.5 * 0.01 + 0.01 + 1e-12
    # heights constant inside a block, different between blocks
    i = round(0.1 / g.ds)
    assert z[i, 5] == z[i + 2, 5]


def _increment_rms(gd_n0: float, ds: float, band: tuple[float, float]) -> float:
    r"""Analytic rms [m] of the sample increment :math:`\Delta z = z(s + \Delta s) - z(s)` of a
    stationary profile with the ISO 8608 PSD :math:`G(n) = G_d(n_0)(n/n_0)^{-2}` on
    ``band`` = :math:`[n_1, n_2]` [cycles/m] (the difference filter has gain
    :math:`|e^{i 2\pi n \Delta s} - 1|^2 = 4\sin^2(\pi n \Delta s)`):

    .. math::

        \sigma_\Delta^2 = 4 G_d(n_0) n_0^2 \int_{n_1}^{n_2} \frac{\sin^2(a n)}{n^2}\,dn
        = 4 G_d(n_0) n_0^2 \left[F(n_2) - F(n_1)\right],\quad
        F(n) = -\frac{\sin^2(a n)}{n} + a\,\mathrm{Si}(2 a n),\ a = \pi\Delta s

    (:math:`F' = \sin^2(an)/n^2`; Si the sine integral). Class E, Δs = 0.05 m, band 0.05-5
    cycles/m: :math:`\sigma_\Delta` = 4.32 mm.
    """
    a = np.pi * ds

    def prim(n: float) -> float:
        return float(-np.sin(a * n) ** 2 / n + a * special.sici(2.0 * a * n)[0])

    lo, hi = band
    return float(np.sqrt(4.0 * gd_n0 * road.N0**2 * (prim(hi) - prim(lo))))


def test_sections_blend_roughness() -> None:
    """Two sections A | E: the rms ratio is sqrt(4096/16) = 16, and there is no step at the
    boundary, judged against the analytic increment rms of the rougher class
    (:func:`_increment_rms`): in the 6 m window around s = 300 m (120 increments) a Gaussian
    increment of rms <= sigma_E exceeds 4.5 sigma_E with probability <= 120 x 2 Phi(-4.5)
    = 8e-4, while a step of height h adds h to one increment. The same road without the
    cross-fade (``blend = 0``: the envelope jumps from sqrt(Gd_A) to sqrt(Gd_E), a step of
    (sqrt(Gd_E) - sqrt(Gd_A)) x the unit field there, ~7 sigma_E on this seed) must fail the
    check, so the check can catch the step it is there for."""
    band = (0.05, 5.0)
    cfg = road.TrackConfig(name="two", sections=(road.Section(length=300.0, iso_class="A"),
                                                 road.Section(length=300.0, iso_class="E")),
                           ds=DS, dy=0.5, width=1.0, seed=2, band=band)
    tr = road.build_track(cfg)
    z = tr.grid.z[:, 1]
    s = tr.grid.s
    ratio = z[(s > 320) & (s < 600)].std() / z[(s > 0) & (s < 280)].std()
    assert ratio == pytest.approx(np.sqrt(256.0), rel=0.35)
    sig = {c: _increment_rms(road.ISO8608_GD_N0[c], DS, band) for c in "AE"}
    dz = np.diff(z)
    s1 = s[1:]
    # the oracle's scale holds away from the boundary: increment rms of each class
    for c, m in (("A", (s1 > 5.0) & (s1 < 295.0)), ("E", (s1 > 305.0) & (s1 < 595.0))):
        assert np.sqrt(np.mean(dz[m] ** 2)) == pytest.approx(sig[c], rel=0.05), c
    near = (s1 > 297.0) & (s1 < 303.0)
    limit = 4.5 * sig["E"]
    assert np.abs(dz[near]).max() <= limit  # no step at the boundary
    stepped = road.build_track(road.TrackConfig(**{**cfg.__dict__, "blend": 0.0})).grid.z[:, 1]
    assert np.abs(np.diff(stepped)[near]).max() > limit  # ... which catches a step
    assert tr.section_at(310.0) == ""
    assert tr.section_start[1] == 300.0


def test_bilinear_lookup_is_exact_for_bilinear_surfaces() -> None:
    s = np.arange(0.0, 5.0, 0.1)
    y = np.arange(-1.0, 1.01, 0.25)
    z = 0.01 * s[:, None] + 0.02 * y[None, :] + 0.003 * s[:, None] * y[None, :]
    g = road.RoadGrid(z=z, s0=0.0, ds=0.1, y0=-1.0, dy=0.25, curvature=np.zeros(s.size))
    rng = np.random.default_rng(0)
    sq = rng.uniform(0.0, 4.9, 200)
    yq = rng.uniform(-1.0, 1.0, 200)
    np.testing.assert_allclose(g.height(sq, yq), 0.01 * sq + 0.02 * yq + 0.003 * sq * yq,
                               atol=1e-14)
    # clamped beyond the edges
    assert g.height(-3.0, -5.0) == pytest.approx(z[0, 0])
    np.testing.assert_allclose(g.profile(0.1), 0.01 * s + 0.02 * 0.1 + 0.003 * s * 0.1)


def test_default_track_loads_and_is_sane() -> None:
    tf = road.load_tracks()
    assert tf.default == "proving_ground"
    cfg = tf.get()
    assert 30.0 <= cfg.speed_kmh <= 50.0
    tr = road.build_track(cfg)
    assert tr.grid.length == pytest.approx(cfg.length)
    assert {"pave", "cleats", "rough_d"} <= {sec.name for sec in cfg.sections}
    assert np.abs(tr.grid.z).max() < 0.15
    with pytest.raises(road.RoadError, match="no track 'nope'"):
        tf.get("nope")


def test_config_errors_name_the_key() -> None:
    base = {"name": "x", "sections": [{"length": 10.0, "iso_class": "C"}]}
    road.TrackConfig.from_dict(base, "f.yaml")
    with pytest.raises(ConfigError, match=r"f.yaml: unknown key t.sections\[0\].lenght"):
        road.TrackConfig.from_dict({"name": "x", "sections": [{"lenght": 1.0}]}, "f.yaml", "t")
    with pytest.raises(ConfigError, match=r"sections\[0\].iso_class"):
        road.TrackConfig.from_dict({"name": "x", "sections": [{"length": 1.0, "iso_class": "Z"}]},
                                   "f.yaml")
    bad_ob = {"name": "x", "sections": [{"length": 5.0, "obstacles": [{"type": "ramp"}]}]}
    with pytest.raises(ConfigError, match=r"obstacles\[0\].type"):
        road.TrackConfig.from_dict(bad_ob, "f.yaml")
    bad_h = {"name": "x", "sections": [{"length": 5.0, "obstacles": [
        {"type": "bump", "height": 0.01, "hieght": 2}]}]}
    with pytest.raises(ConfigError, match=r"obstacles\[0\].hieght"):
        road.TrackConfig.from_dict(bad_h, "f.yaml")
    with pytest.raises(ConfigError, match="ds"):
        road.TrackConfig.from_dict({**base, "ds": -1.0}, "f.yaml")
    with pytest.raises(ConfigError, match="unknown key wrong"):
        road.tracks_from_dict({"tracks": {"a": base}, "wrong": 1}, "f.yaml")


def test_closed_loop_track_wraps_seamlessly() -> None:
    cfg = road.TrackConfig(name="loop", sections=(road.Section(length=150.0, iso_class="D"),
                                                  road.Section(length=50.0, iso_class="B")),
                           ds=0.02, dy=0.25, width=2.0, seed=9, loop=True)
    g = road.build_track(cfg).grid
    assert g.period == pytest.approx(200.0)
    np.testing.assert_array_equal(g.z[-1], g.z[0])
    s = np.linspace(0.0, 200.0, 777)
    np.testing.assert_allclose(g.height(s + 200.0, 0.3), g.height(s, 0.3), atol=1e-12)
    np.testing.assert_allclose(g.height(s - 400.0, -0.7), g.height(s, -0.7), atol=1e-12)
    d = np.abs(np.diff(g.z[:, 2]))
    assert abs(g.z[1, 2] - g.z[0, 2]) <= np.percentile(d, 99.9)  # no step at the lap joint
    assert abs(g.z[-1, 2] - g.z[-2, 2]) <= np.percentile(d, 99.9)
    open_grid = road.build_track(road.TrackConfig(**{**cfg.__dict__, "loop": False})).grid
    assert open_grid.period == 0.0
    assert open_grid.height(1e4, 0.0) == pytest.approx(open_grid.z[-1, 4])  # clamped
    assert road.load_tracks().get().loop
    assert road.build_track(cfg).section_at(410.0) == ""
