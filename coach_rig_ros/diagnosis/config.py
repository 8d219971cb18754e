"""Diagnosis settings: ``config/diagnosis.yaml`` -> one validated frozen dataclass.

Every section is the config dataclass of the module that uses it, so the schema lives next to
the code it parameterises: ``ccf`` / ``lsq`` (:mod:`.sensitivity`), ``selection``
(:mod:`.selection`), ``screen`` (:mod:`.screening`), ``discrepancy`` (:mod:`.discrepancy`).
Unknown keys, wrong types and values out of range raise
:class:`~coach_rig_ros.config.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from coach_rig_ros.channels import config_dir
from coach_rig_ros.config import build, load
from coach_rig_ros.diagnosis.basins import BasinConfig
from coach_rig_ros.diagnosis.budget import BudgetConfig
from coach_rig_ros.diagnosis.discrepancy import DiscrepancyConfig
from coach_rig_ros.diagnosis.mean_fit import MeanFitConfig
from coach_rig_ros.diagnosis.modal_evidence import ModalConfig
from coach_rig_ros.diagnosis.screening import ScreenConfig
from coach_rig_ros.diagnosis.selection import SelectionConfig
from coach_rig_ros.diagnosis.sensitivity import CCFConfig, LadderConfig, LSQConfig
from coach_rig_ros.signals.quality import QualityConfig


@dataclass(frozen=True)
class DiagnosisConfig:
    """All diagnosis settings.

    Attributes:
        method: default fitting route of a hypothesis, ``lsq`` (sensitivities,
            Levenberg-Marquardt) or ``ccf`` (thesis 3.4: CCF design + quadratic surfaces).
        methods: route per hypothesis name overriding ``method`` (``damping: ccf``, the
            thesis's route for the damping level; ``modes: ladder``, the discrete search of
            the integer mode count); names not among the hypotheses are ignored.
        ccf, lsq: route settings (defaults tuned for diagnosis, see ``diagnosis.yaml``: two
            CCF refinements, LM from the screening point with a 0.03 coded finite-difference
            step, ``ftol`` 1e-3 and 10 iterations); ladder: the integer route (5 coarse levels,
            4 integers per stage); screen: the screening stage before the fits;
        lack_of_fit: weighted RSS per residual above which a ``damping`` cause is refined by
            the banded law (``damping:banded``, :mod:`.pipeline` step 5b); 0 = never.
        pair_partners: second families fitted together with the named cause when the
            discrepancy left after it still shows a finding or a suspect triad
            (:mod:`.pipeline` step 7); 0 = single families only.
        selection: model selection and its significance guard;
        discrepancy: the discrepancy picture and the residual vector. Its window median
            (``band_ratio: window_median``) goes with the model-form budget: with noise-only
            weights (``budget.members: 0``, the closed world) the cells are the whole record's
            ratios -- the ``band_dof`` weights are that estimate's variance, the closed world
            has no event the model does not have, and on a 6 s record (two 4 s segments) the
            medians flatten the mounts' RSS far from the optimum (x 0.65-1: 306-349 against
            the record's 549-829) so that a fit stalls there.
        budget: the model-form error budget (:mod:`.budget`): nuisance ensemble and its
            covariance in the residual weights.
        data_quality: the screening of the measured channels for instrument faults
            (clipped, stuck, flat, non-finite; :mod:`coach_rig_ros.signals.quality`) against
            the nominal run, and whether faulty channels are left out of the evidence.
        modal: the modal evidence (:mod:`.modal_evidence`): the measured body modes against
            the model's, road-invariant, judging the band-energy verdict.
        mean_fit: the named cause's parameters refined on the extended model's
            ensemble-mean prediction (:mod:`.mean_fit`; with the model-form budget only).
        basins: restarts of the named cause's fit from the screening points outside its
            basin, and the margin within which another minimum widens its interval
            (:mod:`.basins`).
    """

    method: Literal["ccf", "lsq"] = "lsq"
    methods: dict[str, Literal["ccf", "lsq", "ladder"]] = field(
        default_factory=lambda: {"damping": "ccf", "modes": "ladder"})
    ccf: CCFConfig = field(default_factory=lambda: CCFConfig(refinements=2))
    lsq: LSQConfig = field(
        default_factory=lambda: LSQConfig(step=0.03, max_iter=10, ftol=1e-3))
    ladder: LadderConfig = field(default_factory=LadderConfig)
    screen: ScreenConfig = field(default_factory=ScreenConfig)
    lack_of_fit: float = 1.0
    pair_partners: int = 1
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    discrepancy: DiscrepancyConfig = field(default_factory=DiscrepancyConfig)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    data_quality: QualityConfig = field(default_factory=QualityConfig)
    modal: ModalConfig = field(default_factory=ModalConfig)
    mean_fit: MeanFitConfig = field(default_factory=MeanFitConfig)
    basins: BasinConfig = field(default_factory=BasinConfig)

    def __post_init__(self) -> None:
        if self.budget.members == 0 and self.discrepancy.band_ratio != "record":
            object.__setattr__(self, "discrepancy",
                               dataclasses.replace(self.discrepancy, band_ratio="record"))


def load_diagnosis_config(path: str | Path | None = None) -> DiagnosisConfig:
    """Load the ``diagnosis`` section of ``path`` (default the bundled ``diagnosis.yaml``)."""
    p = Path(path) if path is not None else config_dir() / "diagnosis.yaml"
    return load(DiagnosisConfig, p, section="diagnosis")


def diagnosis_config_from_dict(d: dict[str, Any], source: str = "<diagnosis>") -> DiagnosisConfig:
    """Build from a plain mapping (the content of the ``diagnosis`` section)."""
    return build(DiagnosisConfig, d, source=source, key="diagnosis")
