r"""Assembly of the flexible body with the multibody parts; static equilibrium; linearisation.

The state vector :math:`z = [q;\ z_1; \dots; z_P]` holds the FlexBody generalised coordinates
:math:`q` followed by six dof per rigid part, in a small-motion formulation; the equations of
motion have diagonal mass, modal damping and modal stiffness matrices and the element rows
``s = B z`` (:class:`Assembly`, :func:`build_assembly`, :func:`build_coach`; the state, the
equations of motion and the force elements' coupling in detail: :mod:`.model`). Static
equilibrium (:func:`static_equilibrium`, :mod:`.statics`): the spindles held, Newton with the
air-spring levelling, the horizontal rods beyond a statically determinate set zeroed, axle loads
from the rod reactions checked against the configured targets
(:func:`required_body_mass_properties` gives the body mass and CoG the structure model must be
tuned to). :func:`system_modes` linearises about the static state (sprung-mass
bounce/pitch/roll, powertrain mount modes; :mod:`.modes`); :func:`vehicle_summary` prints both
(:mod:`.report`).

**Modules** (each public name below is re-exported here):

* :mod:`.config` — ``config/vehicle.yaml``: :class:`VehicleConfig`, :class:`RigConfig`,
  :class:`TargetsConfig`, :func:`load_vehicle_config`, :data:`DEFAULT_CONFIG`, :data:`AXES`;
  the default coach's parts (:func:`coach_subsystem`) and the body mass target
  (:class:`BodyMassTarget`, :func:`required_body_mass_properties`).
* :mod:`.model` — :class:`Assembly`, :func:`build_assembly`, :func:`build_coach`;
  :class:`AssemblyError`.
* :mod:`.statics` — :class:`StaticSolution`, :func:`static_equilibrium`.
* :mod:`.modes` — :class:`LinearModel`, :func:`linearise`, :class:`SystemModes`,
  :func:`system_modes`, :func:`modal_energy`, :func:`body_rigid_operator`.
* :mod:`.report` — :func:`vehicle_summary`.
"""

from __future__ import annotations

from coach_rig_ros.vehicle.assembly.config import (
    AXES as AXES,  # public, imported by vehicle.sensors; not in __all__ (as before the split)
)
from coach_rig_ros.vehicle.assembly.config import (
    DEFAULT_CONFIG as DEFAULT_CONFIG,  # public, imported by tests; not in __all__ (as before)
)
from coach_rig_ros.vehicle.assembly.config import (
    BodyMassTarget,
    RigConfig,
    TargetsConfig,
    VehicleConfig,
    coach_subsystem,
    load_vehicle_config,
    required_body_mass_properties,
)
from coach_rig_ros.vehicle.assembly.model import (
    Assembly,
    AssemblyError,
    build_assembly,
    build_coach,
)
from coach_rig_ros.vehicle.assembly.modes import (
    LinearModel,
    SystemModes,
    body_rigid_operator,
    linearise,
    modal_energy,
    system_modes,
)
from coach_rig_ros.vehicle.assembly.report import vehicle_summary
from coach_rig_ros.vehicle.assembly.statics import StaticSolution, static_equilibrium
from coach_rig_ros.vehicle.force_elements import KIND_DAMPER, KIND_LINEAR

__all__ = [
    "KIND_DAMPER", "KIND_LINEAR", "Assembly", "AssemblyError", "BodyMassTarget",
    "LinearModel", "RigConfig", "StaticSolution", "SystemModes", "TargetsConfig",
    "VehicleConfig", "body_rigid_operator", "build_assembly", "build_coach", "coach_subsystem",
    "linearise", "load_vehicle_config", "modal_energy", "required_body_mass_properties",
    "static_equilibrium",
    "system_modes", "vehicle_summary",
]
