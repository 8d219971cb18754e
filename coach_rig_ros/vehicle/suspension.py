r"""Front independent suspension and rigid rear drive axle (small-motion multibody formulation).

Front, per side (``s`` = L/R, body points ``FS_{s}_*`` of ``docs/points.md``): the wheel carrier
(knuckle + hub + brake + wheel, plus its share of the arms) is one rigid part with six dof
about its CoG. Linearised double wishbone: the two lower links ``FS_{s}_lca_front/rear`` meet
at the lower ball joint and the two upper links ``FS_{s}_uca_front/rear`` at the upper ball
joint; each link is an axial spring along its design axis (link + rubber bushings in series,
stiffness ``link_stiffness``), so each ball joint is constrained to move normal to its arm
plane — the small-motion kinematics of an A-arm. The steering (drag link from the steering box
``FS_steering`` to the left steering arm, track rod between the two steering arms) removes the
steer dof. What remains is wheel travel carried by the air spring (with internal bump stop),
the damper (with internal rebound stop) and the anti-roll bar (torsion bar on the body at
``FS_{s}_arb`` with drop links to the carrier).

Rear: the drive axle (housing, differential, hubs, brakes, twin wheels) is one rigid part:
bounce, roll, and compliant fore-aft / lateral / yaw / wind-up through two longitudinal lower
links (``RA_{s}_lower_link``) and two inclined upper V-links (``RA_{s}_upper_link``, lateral
location), four air springs (``RA_{s}_airspring_front/rear``), four dampers
(``RA_{s}_damper_front/rear``) and an anti-roll bar (``RA_{s}_arb``).

Coordinates in the config are given for the right side (y > 0) and mirrored for the left.
Air-spring levelling circuits: one per front bag, one per rear side (front and rear bag of a
side on one valve), as on coaches with three/four-point levelling.
"""

from __future__ import annotations

from dataclasses import dataclass

from coach_rig_ros.vehicle.force_elements import (
    AirSpringLaw,
    BumpStopLaw,
    DamperCurve,
    LinearLaw,
)
from coach_rig_ros.vehicle.topology import (
    BODY,
    AntiRollBar,
    Attachment,
    RigidPart,
    Strut,
    Subsystem,
    Vec3,
    Wheel,
    mirror,
)


@dataclass(frozen=True)
class AntiRollBarConfig:
    """Torsion bar: torsional stiffness [N m/rad], lever arm [m], row damping [N s/m]."""

    torsional_stiffness: float
    lever_arm: float
    damping: float = 0.0


@dataclass(frozen=True)
class FrontSuspensionConfig:
    """Front independent suspension (right-side coordinates [m], mirrored for the left)."""

    carrier_mass: float
    carrier_inertia: Vec3
    carrier_cog: Vec3
    wheel_centre: Vec3
    lower_ball_joint: Vec3
    upper_ball_joint: Vec3
    airspring_seat: Vec3
    damper_lower: Vec3
    arb_droplink: Vec3
    steering_arm: Vec3
    drag_link_arm: Vec3
    link_stiffness: float
    link_damping: float
    steering_stiffness: float
    airspring: AirSpringLaw
    bumpstop: BumpStopLaw
    rebound_stop: BumpStopLaw
    damper: DamperCurve
    arb: AntiRollBarConfig


@dataclass(frozen=True)
class RearAxleConfig:
    """Rigid drive axle (right-side coordinates [m], mirrored for the left)."""

    axle_mass: float
    axle_inertia: Vec3
    axle_cog: Vec3
    wheel_centre: Vec3
    lower_link_axle: Vec3
    upper_link_axle: Vec3
    airspring_seat_front: Vec3
    airspring_seat_rear: Vec3
    damper_lower_front: Vec3
    damper_lower_rear: Vec3
    arb_droplink: Vec3
    link_stiffness: float
    link_damping: float
    airspring: AirSpringLaw
    bumpstop: BumpStopLaw
    rebound_stop: BumpStopLaw
    damper: DamperCurve
    arb: AntiRollBarConfig


def front_carrier_name(side: str) -> str:
    return f"front_carrier_{side}"


REAR_AXLE = "rear_axle"


def build_front_suspension(cfg: FrontSuspensionConfig) -> Subsystem:
    """Both front corners, steering and anti-roll bar as a :class:`Subsystem`."""
    parts: list[RigidPart] = []
    elements: list = []
    wheels: list[Wheel] = []
    levelling: list[tuple[str, tuple[str, ...]]] = []
    lin = LinearLaw(cfg.link_stiffness, cfg.link_damping)
    for s in ("L", "R"):
        name = front_carrier_name(s)
        parts.append(RigidPart(name, cfg.carrier_mass, mirror(cfg.carrier_cog, s),
                               cfg.carrier_inertia))

        def on(p: Vec3, _name: str = name, _s: str = s) -> Attachment:
            return Attachment(_name, mirror(p, _s))

        def body(point: str, _s: str = s) -> Attachment:
            return Attachment(BODY, f"FS_{_s}_{point}")

        elements += [
            Strut(f"FS_{s}_airspring", body("airspring"), on(cfg.airspring_seat),
                  (cfg.airspring, cfg.bumpstop)),
            Strut(f"FS_{s}_damper", body("damper"), on(cfg.damper_lower),
                  (cfg.damper, cfg.rebound_stop)),
            Strut(f"FS_{s}_lca_front", body("lca_front"), on(cfg.lower_ball_joint), (lin,)),
            Strut(f"FS_{s}_lca_rear", body("lca_rear"), on(cfg.lower_ball_joint), (lin,)),
            Strut(f"FS_{s}_uca_front", body("uca_front"), on(cfg.upper_ball_joint), (lin,)),
            Strut(f"FS_{s}_uca_rear", body("uca_rear"), on(cfg.upper_ball_joint), (lin,)),
        ]
        wheels.append(Wheel(f"F{s}", name, mirror(cfg.wheel_centre, s), steered=True))
        levelling.append((f"front_{s}", (f"FS_{s}_airspring",)))
    steer = LinearLaw(cfg.steering_stiffness, cfg.link_damping)
    elements += [
        Strut("FS_steering", Attachment(BODY, "FS_steering"),
              Attachment(front_carrier_name("L"), mirror(cfg.drag_link_arm, "L")), (steer,)),
        Strut("FS_track_rod", Attachment(front_carrier_name("L"), mirror(cfg.steering_arm, "L")),
              Attachment(front_carrier_name("R"), mirror(cfg.steering_arm, "R")), (steer,)),
        AntiRollBar("FS_arb",
                    Attachment(BODY, "FS_L_arb"),
                    Attachment(front_carrier_name("L"), mirror(cfg.arb_droplink, "L")),
                    Attachment(BODY, "FS_R_arb"),
                    Attachment(front_carrier_name("R"), mirror(cfg.arb_droplink, "R")),
                    cfg.arb.torsional_stiffness, cfg.arb.lever_arm, cfg.arb.damping),
    ]
    return Subsystem(tuple(parts), tuple(elements), tuple(wheels), tuple(levelling))


def build_rear_axle(cfg: RearAxleConfig) -> Subsystem:
    """Rigid drive axle with links, four air springs, four dampers and anti-roll bar."""
    part = RigidPart(REAR_AXLE, cfg.axle_mass, cfg.axle_cog, cfg.axle_inertia)
    lin = LinearLaw(cfg.link_stiffness, cfg.link_damping)
    elements: list = []
    wheels: list[Wheel] = []
    levelling: list[tuple[str, tuple[str, ...]]] = []
    for s in ("L", "R"):
        def on(p: Vec3, _s: str = s) -> Attachment:
            return Attachment(REAR_AXLE, mirror(p, _s))

        def body(point: str, _s: str = s) -> Attachment:
            return Attachment(BODY, f"RA_{_s}_{point}")

        elements += [
            Strut(f"RA_{s}_airspring_front", body("airspring_front"),
                  on(cfg.airspring_seat_front), (cfg.airspring, cfg.bumpstop)),
            Strut(f"RA_{s}_airspring_rear", body("airspring_rear"),
                  on(cfg.airspring_seat_rear), (cfg.airspring,)),
            Strut(f"RA_{s}_damper_front", body("damper_front"), on(cfg.damper_lower_front),
                  (cfg.damper, cfg.rebound_stop)),
            Strut(f"RA_{s}_damper_rear", body("damper_rear"), on(cfg.damper_lower_rear),
                  (cfg.damper,)),
            Strut(f"RA_{s}_lower_link", body("lower_link"), on(cfg.lower_link_axle), (lin,)),
            Strut(f"RA_{s}_upper_link", body("upper_link"), on(cfg.upper_link_axle), (lin,)),
        ]
        wheels.append(Wheel(f"R{s}", REAR_AXLE, mirror(cfg.wheel_centre, s)))
        levelling.append((f"rear_{s}", (f"RA_{s}_airspring_front", f"RA_{s}_airspring_rear")))
    elements.append(AntiRollBar(
        "RA_arb",
        Attachment(BODY, "RA_L_arb"), Attachment(REAR_AXLE, mirror(cfg.arb_droplink, "L")),
        Attachment(BODY, "RA_R_arb"), Attachment(REAR_AXLE, mirror(cfg.arb_droplink, "R")),
        cfg.arb.torsional_stiffness, cfg.arb.lever_arm, cfg.arb.damping))
    return Subsystem((part,), tuple(elements), tuple(wheels), tuple(levelling))
