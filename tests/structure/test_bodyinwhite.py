"""Body-in-white generator: config validation, mass tuning, global modes, regions, snapping."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from coach_rig_ros.config import ConfigError
from coach_rig_ros.structure.bodyinwhite import (
    DEFAULT_CONFIG_PATH,
    SECTION_NAMES,
    BodyModel,
    BodyModelError,
    build_body,
    load_body_config,
    scale_region_stiffness,
)
from coach_rig_ros.structure.modeshapes import classify_modes, free_modes

COARSE = 1.0  # [m] coarsest mesh; global modes converged to ~1 % (see test below)


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return build_body(load_body_config(element_length=COARSE))


def test_coarse_mesh_is_a_few_thousand_dof_and_fine_mesh_over_100k() -> None:
    coarse = build_body(load_body_config(element_length=COARSE))
    assert 2500 <= coarse.n_dof <= 5000
    fine = build_body(load_body_config(element_length=0.05))
    assert fine.n_dof >= 100_000
    assert fine.mass == pytest.approx(coarse.mass, rel=1e-9)


def test_mass_and_cog_hit_the_configured_targets(body: BodyModel) -> None:
    tun = body.config.tuning
    assert body.tuned_mass == pytest.approx(tun.target_mass, rel=1e-9)
    np.testing.assert_allclose(body.tuned_cog, tun.target_cog, atol=1e-6)
    # the default config is set up so that the laden body is 10.7 t at (3.3617, 0, 1.6) m:
    # with the vehicle's 3.8 t of multibody parts the axle loads are 5.6 t / 8.9 t
    assert body.mass == pytest.approx(10700.0, rel=1e-6)
    np.testing.assert_allclose(body.cog, (3.3617, 0.0, 1.6), atol=1e-4)
    assert sum(body.mass_breakdown.values()) == pytest.approx(body.mass, rel=1e-9)
    # tuning only rescales tunable items; the payload is left as configured
    assert body.nsm_scales["passengers"] == 1.0
    lo, hi = tun.scale_bounds
    assert all(lo <= s <= hi for s in body.nsm_scales.values())
    # inertia about the CoG is symmetric positive definite with a slender-body ordering
    ev = np.linalg.eigvalsh(body.inertia)
    assert np.all(ev > 0)
    assert body.inertia[2, 2] > body.inertia[0, 0]


def test_changed_cog_target_is_reached() -> None:
    cfg = load_body_config(element_length=COARSE)
    tun = dataclasses.replace(cfg.tuning, target_cog=(3.55, 0.02, 1.72), target_mass=8000.0)
    m = build_body(dataclasses.replace(cfg, tuning=tun))
    assert m.tuned_mass == pytest.approx(8000.0, rel=1e-9)
    np.testing.assert_allclose(m.tuned_cog, (3.55, 0.02, 1.72), atol=1e-6)


def test_payload_change_moves_total_but_not_the_tuned_body(body: BodyModel) -> None:
    cfg = body.config
    pax = dataclasses.replace(cfg.nonstructural["passengers"], total_kg=3000.0)
    heavy = build_body(cfg.with_changes(nonstructural={**cfg.nonstructural, "passengers": pax}))
    assert heavy.mass == pytest.approx(body.mass + 800.0, rel=1e-9)
    assert heavy.tuned_mass == pytest.approx(body.tuned_mass, rel=1e-12)
    assert heavy.nsm_scales == body.nsm_scales
    assert heavy.cog[2] < body.cog[2]  # passengers sit below the body CoG


def test_unreachable_tuning_target_names_the_item() -> None:
    cfg = load_body_config(element_length=COARSE)
    tun = dataclasses.replace(cfg.tuning, target_mass=30000.0)
    with pytest.raises(BodyModelError, match=r"tuning: nonstructural\.\w+ would need scale"):
        build_body(dataclasses.replace(cfg, tuning=tun))


def test_free_free_body_has_exactly_six_rigid_body_modes(body: BodyModel) -> None:
    modes = free_modes(body.K, body.M, 12)
    f = modes.frequencies_hz
    assert np.sum(f < 0.05) == 6
    assert f[6] > 3.0


def test_default_body_first_torsion_and_vertical_bending_in_band(body: BodyModel) -> None:
    modes = free_modes(body.K, body.M, 30)
    lab = classify_modes(body.xyz, body.M, modes)
    ft = modes.frequencies_hz[lab.first("torsion")]
    fb = modes.frequencies_hz[lab.first("vertical bending")]
    assert 5.0 <= ft <= 9.0
    assert 8.0 <= fb <= 13.0
    assert lab.labels[:6] == ("rigid",) * 6


def test_global_modes_converged_at_the_coarse_mesh(body: BodyModel) -> None:
    fine = build_body(load_body_config(element_length=0.35))
    res = []
    for m in (body, fine):
        modes = free_modes(m.K, m.M, 16)
        lab = classify_modes(m.xyz, m.M, modes)
        res.append([modes.frequencies_hz[lab.first(p)] for p in ("torsion", "vertical bending")])
    np.testing.assert_allclose(res[0], res[1], rtol=0.02)


def test_mode_classifier_recognises_ideal_patterns(body: BodyModel) -> None:
    from coach_rig_ros.structure.modeshapes import Modes, pattern_shares

    x, y, z = body.xyz.T
    u = np.zeros((body.n_nodes, 6))
    th = x - x.mean()
    u[:, 1] = -th * (z - 1.6)
    u[:, 2] = th * y  # twist about the x axis, growing along x
    v = np.zeros((body.n_nodes, 6))
    v[:, 2] = np.cos(2 * np.pi * (x - x.min()) / (x.max() - x.min()))
    shapes = np.c_[u.ravel(), v.ravel()]
    nm = np.asarray(body.M.diagonal()).reshape(-1, 6)[:, :3].mean(axis=1)
    sh = pattern_shares(body.xyz, nm, shapes)
    assert np.argmax(sh[0]) == 2
    assert sh[0, 2] > 0.95
    assert np.argmax(sh[1]) == 0
    assert sh[1, 0] > 0.95
    lab = classify_modes(body.xyz, body.M, Modes(np.array([7.0, 10.0]), shapes))
    assert lab.labels == ("torsion 1", "vertical bending 1")


def test_region_stiffness_scaling_lowers_the_right_frequencies(body: BodyModel) -> None:
    base = free_modes(body.K, body.M, 14).frequencies_hz
    soft_doors = scale_region_stiffness(body, "right_door_portals", 0.2)
    f_doors = free_modes(soft_doors.K, soft_doors.M, 14).frequencies_hz
    soft_roof = scale_region_stiffness(body, "roof", 0.5)
    f_roof = free_modes(soft_roof.K, soft_roof.M, 14).frequencies_hz
    assert np.all(f_doors[6:] <= base[6:] * (1 + 1e-9))
    assert np.all(f_roof[6:] <= base[6:] * (1 + 1e-9))
    assert f_doors[6] < 0.99 * base[6]  # softer portals lower the first (torsion) mode
    # mass is unchanged and the change is local: stiff regions elsewhere keep their elements
    assert soft_doors.M is body.M
    assert soft_doors.config.stiffness_scale == {"right_door_portals": 0.2}
    mask = body.region_mask("right_door_portals")
    np.testing.assert_allclose(soft_doors.beams.E[mask], 0.2 * body.beams.E[mask])
    np.testing.assert_array_equal(soft_doors.beams.E[~mask], body.beams.E[~mask])
    # the config route gives the same stiffness
    via_cfg = build_body(body.config.with_changes(stiffness_scale={"right_door_portals": 0.2}))
    assert abs(via_cfg.K - soft_doors.K).max() < 1e-6 * abs(body.K).max()


def test_regions_cover_the_body(body: BodyModel) -> None:
    for r in ("right_door_portals", "rear_overhang", "roof", "floor", "underframe",
              "front_overhang", "between_axles", "side_walls", "engine_bay"):
        assert body.region_mask(r).any(), r
    xm = body.xyz[body.beams.conn].mean(axis=1)[:, 0]
    assert np.all(xm[body.region_mask("rear_overhang")] > body.config.geometry.rear_wheel_arch[1])
    with pytest.raises(BodyModelError, match="unknown region"):
        body.region_mask("bonnet")


def test_door_openings_have_no_side_wall_members(body: BodyModel) -> None:
    g = body.config.geometry
    a, b = body.xyz[body.beams.conn[:, 0]], body.xyz[body.beams.conn[:, 1]]
    mid = 0.5 * (a + b)
    for x0, x1 in (g.front_door, g.middle_door):
        inside = ((mid[:, 0] > x0 + 1e-3) & (mid[:, 0] < x1 - 1e-3)
                  & (np.abs(mid[:, 1] - g.half_width) < 1e-6)
                  & (mid[:, 2] > g.z_floor + 1e-3) & (mid[:, 2] < g.door_top_z - 1e-3))
        assert not inside.any()
        # the left wall at the same x is closed
        left = ((mid[:, 0] > x0) & (mid[:, 0] < x1) & (np.abs(mid[:, 1] + g.half_width) < 1e-6)
                & (mid[:, 2] > g.z_floor + 1e-3) & (mid[:, 2] < g.door_top_z - 1e-3))
        assert left.any()
    portal_kinds = {SECTION_NAMES[k] for k in body.kinds[body.region_mask("right_door_portals")]}
    assert portal_kinds == {"door_post", "door_header", "door_sill"}


def test_attachment_points_are_nodes_at_their_positions(body: BodyModel) -> None:
    assert len(body.point_names) == 33
    for name, p in body.config.attachments.items():
        np.testing.assert_allclose(body.xyz[body.point_node(name)], p, atol=1e-9)
    with pytest.raises(BodyModelError, match="no attachment point"):
        body.point_node("FS_X_airspring")


def test_nearest_node_snaps_sensor_points(body: BodyModel) -> None:
    node, d = body.nearest_node((3.5, 1.2, 3.3))
    assert d < 0.3
    np.testing.assert_allclose(body.nearest_node(body.xyz[node])[0], node)
    n_roof, _ = body.nearest_node((3.0, 0.0, 10.0), regions=("roof",))
    assert body.node_mask(("roof",))[n_roof]


def test_gauges_sit_on_their_members_at_the_outer_fibre(body: BodyModel) -> None:
    names = [g.name for g in body.gauges]
    assert names == ["TCX03_HB", "TCX04_VB", "TCX04_VF", "TCX09_BAK"]
    for g in body.gauges:
        cfg = body.config.gauges[g.name]
        assert SECTION_NAMES[body.kinds[g.element]] == cfg.member
        assert g.distance < 0.1
        tube = body.config.sections[cfg.member]
        assert max(abs(g.fibre_yz[0]) / (tube.b / 2), abs(g.fibre_yz[1]) / (tube.h / 2)) == 1.0


def test_unknown_config_key_is_rejected_naming_the_key(tmp_path: Path) -> None:
    data = yaml.safe_load(DEFAULT_CONFIG_PATH.read_text())
    data["geometry"]["wheelbase_typo"] = 6.1
    p = tmp_path / "body.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"geometry\.wheelbase_typo"):
        load_body_config(p)
    data = yaml.safe_load(DEFAULT_CONFIG_PATH.read_text())
    data["nonstructural"]["roof"]["regions"] = ["attic"]
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"nonstructural\.roof.*unknown region attic"):
        load_body_config(p)
    data = yaml.safe_load(DEFAULT_CONFIG_PATH.read_text())
    del data["sections"]["pillar"]
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="missing section pillar"):
        load_body_config(p)


def test_config_overrides_are_validated() -> None:
    with pytest.raises(BodyModelError, match="element_length"):
        load_body_config(element_length=0.0)


@pytest.mark.parametrize("region", ["right_door_portals", "rear_overhang", "roof"])
def test_region_scaling_shifts_follow_modal_strain_energy(body: BodyModel, region: str) -> None:
    """First-order perturbation: d(ω²)/ω² = (factor - 1) x (strain-energy share of the region)."""
    from coach_rig_ros.structure.beam import _transformation as transformation
    from coach_rig_ros.structure.beam import element_dofs, local_frames, stiffness_local

    base = free_modes(body.K, body.M, 12)
    L, R = local_frames(body.xyz, body.beams.conn, body.beams.orient)
    T = transformation(R)
    Kg = T.transpose(0, 2, 1) @ stiffness_local(L, body.beams) @ T
    ue = base.shapes[element_dofs(body.beams.conn)]  # (n_e, 12, n_modes)
    se = np.einsum("eim,eij,ejm->em", ue, Kg, ue)
    share = se[body.region_mask(region)].sum(0) / se.sum(0)
    factor = 0.95
    soft = scale_region_stiffness(body, region, factor)
    f_new = free_modes(soft.K, soft.M, 12).frequencies_hz
    actual = (f_new[6:] / base.frequencies_hz[6:]) ** 2 - 1
    predicted = (factor - 1) * share[6:]
    np.testing.assert_allclose(actual, predicted, rtol=0.3, atol=3e-4)
    assert predicted.min() < -1e-3  # the region matters for at least one of these modes
