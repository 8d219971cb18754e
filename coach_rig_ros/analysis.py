"""The analyzer's job as one function, shared by ``coach-rig analyze`` and the analyzer node.

Both the offline CLI and the node call :func:`analyze` on the same two time histories, so
they produce identical numbers (the node receives the bags' samples bit-exactly over DDS).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from coach_rig_ros.channels import config_dir, load_catalog
from coach_rig_ros.config import ConfigError, load_section
from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.report.html import write_report
from coach_rig_ros.signals.correlation import CorrelationConfig, CorrelationResult, correlate
from coach_rig_ros.timehistory import TimeHistory


class AnalysisError(CoachRigError):
    """Measured and simulated data cannot be correlated."""


def load_correlation_config(path: str | Path | None = None) -> CorrelationConfig:
    """``correlation:`` section of a YAML file (default ``config/correlation.yaml``)."""
    p = Path(path) if path else config_dir() / "correlation.yaml"
    section = load_section(p, "correlation")
    try:
        return CorrelationConfig.from_dict(section)
    except CoachRigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def common_channels(measured: TimeHistory, simulated: TimeHistory,
                    spec: str | None = None) -> tuple[str, ...]:
    """Channels to correlate: ``spec`` (catalog selection) or every measured channel that the
    simulation also has, in measured order. Requested channels missing on either side are
    named."""
    if spec:
        wanted = load_catalog().resolve(spec)
        missing_m = [c for c in wanted if c not in measured.names]
        missing_s = [c for c in wanted if c not in simulated.names]
        if missing_m or missing_s:
            raise AnalysisError(f"requested channels missing: measured {missing_m}, "
                                f"simulated {missing_s}")
        return wanted
    names = tuple(n for n in measured.names if n in simulated.names)
    if not names:
        raise AnalysisError(f"no common channels between {measured.source or 'measured'} and "
                            f"{simulated.source or 'simulated'}")
    return names


@dataclass(frozen=True)
class Analysis:
    result: CorrelationResult
    report_html: Path | None


def analyze(measured: TimeHistory, simulated: TimeHistory,
            config: CorrelationConfig | None = None, channels: str | None = None,
            out_dir: str | Path | None = None) -> Analysis:
    """Correlate, and write ``report.json``/``report.html``/PNGs into ``out_dir`` if given."""
    cfg = config or load_correlation_config()
    names = common_channels(measured, simulated, channels)
    result = correlate(measured, simulated, cfg, names)
    html = None
    if out_dir is not None:
        html = write_report(result, measured, simulated, out_dir,
                            load_catalog().groups(names))
    return Analysis(result, html)
