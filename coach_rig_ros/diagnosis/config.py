"""Diagnosis settings: ``config/diagnosis.yaml`` -> one validated frozen dataclass.

Every section is the config dataclass of the module that uses it, so the schema lives next to
the code it parameterises: ``ccf`` / ``lsq`` (:mod:`.sensitivity`), ``selection``
(:mod:`.selection`), ``discrepancy`` (:mod:`.discrepancy`). Unknown keys, wrong types and values
out of range raise :class:`~coach_rig_ros.config.ConfigError` naming the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import build, load
from coach_rig_ros.diagnosis.discrepancy import DiscrepancyConfig
from coach_rig_ros.diagnosis.selection import SelectionConfig
from coach_rig_ros.diagnosis.sensitivity import CCFConfig, LSQConfig


@dataclass(frozen=True)
class DiagnosisConfig:
    """All diagnosis settings.

    Attributes:
        method: default fitting route of a hypothesis, ``lsq`` (sensitivities,
            Levenberg-Marquardt) or ``ccf`` (thesis 3.4: CCF design + quadratic surfaces).
        ccf, lsq: route settings; selection: model selection and its significance guard;
        discrepancy: the discrepancy picture and the residual vector.
    """

    method: Literal["ccf", "lsq"] = "lsq"
    ccf: CCFConfig = field(default_factory=CCFConfig)
    lsq: LSQConfig = field(default_factory=LSQConfig)
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    discrepancy: DiscrepancyConfig = field(default_factory=DiscrepancyConfig)


def load_diagnosis_config(path: str | Path | None = None) -> DiagnosisConfig:
    """Load the ``diagnosis`` section of ``path`` (default the bundled ``diagnosis.yaml``)."""
    p = Path(path) if path is not None else config_dir() / "diagnosis.yaml"
    return load(DiagnosisConfig, p, section="diagnosis")


def diagnosis_config_from_dict(d: dict[str, Any], source: str = "<diagnosis>") -> DiagnosisConfig:
    """Build from a plain mapping (the content of the ``diagnosis`` section)."""
    return build(DiagnosisConfig, d, source=source, key="diagnosis")
