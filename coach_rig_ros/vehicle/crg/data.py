"""The contents of an OpenCRG file (:class:`CrgData`, raw: before modifiers and conversion),
the data formats (:mod:`coach_rig_ros.vehicle.crg.reader` describes them) and
:class:`CrgError`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from coach_rig_ros.errors import CoachRigError

CrgFormat = Literal["LRFI", "LDFI"]
"""The ASCII formats this package writes."""
CrgFileFormat = Literal["LRFI", "LDFI", "KRBI", "KDBI", "LRBI", "LDBI"]
"""The formats it reads."""
_WIDTH: dict[str, int] = {"LRFI": 10, "LDFI": 20}
_PER_RECORD: dict[str, int] = {"LRFI": 8, "LDFI": 4}
_BINARY: dict[str, tuple[str, bool]] = {"KRBI": (">f4", False), "KDBI": (">f8", False),
                                        "LRBI": (">f4", True), "LDBI": (">f8", True)}
_FORMATS = frozenset(_WIDTH) | frozenset(_BINARY)


class CrgError(CoachRigError):
    """Unreadable/unsupported OpenCRG file or invalid CRG data; the message names the file/line."""


@dataclass(frozen=True)
class CrgData:
    """Contents of an OpenCRG file (raw, before modifiers and conversion to a road grid).

    Attributes:
        u: (n_u,) reference-line coordinate of each cross section [m], uniform.
        v: (n_v,) long-section positions [m], ascending, **positive left**.
        z: (n_u, n_v) heights relative to the reference line [m]; NaN = missing.
        phi: (n_u,) heading [rad] or ``None`` (straight); phi[0] is the start heading
            (``REFERENCE_LINE_START_PHI``), phi[i] the heading of the segment from row i-1 to i.
        slope: (n_u,) longitudinal slope [m/m] per segment (slope[0] unused) or ``None``.
        banking: (n_u,) cross slope [m/m] per row or ``None``.
        comment: the ``$CT`` text.
        params: ``$ROAD_CRG`` values by upper-case key.
        options: ``$ROAD_CRG_OPTS`` raw key/value strings (not applied).
        modifiers: ``$ROAD_CRG_MODS`` raw key/value strings, or ``None`` when the file has no
            such block (then OpenCRG's default modifiers apply, see
            :mod:`coach_rig_ros.vehicle.crg.modifiers`).
        fmt: data format the file used / will be written in.
        source: the file it was read from ("" if built in memory); named in error messages.
    """

    u: np.ndarray
    v: np.ndarray
    z: np.ndarray
    phi: np.ndarray | None = None
    slope: np.ndarray | None = None
    banking: np.ndarray | None = None
    comment: str = ""
    params: dict[str, float] = field(default_factory=dict)
    options: dict[str, str] = field(default_factory=dict)
    modifiers: dict[str, str] | None = None
    fmt: CrgFileFormat = "LRFI"
    source: str = ""

    def __post_init__(self) -> None:
        nu, nv = self.u.shape[0], self.v.shape[0]
        if self.z.shape != (nu, nv):
            raise CrgError(f"CRG data: z shape {self.z.shape} != (n_u, n_v) = ({nu}, {nv})")
        if nu < 2:
            raise CrgError("CRG data: need at least 2 cross sections")
        if nv < 2:
            raise CrgError("CRG data: need at least 2 long sections")
        if not np.all(np.diff(self.v) > 1e-6):
            raise CrgError("CRG data: long-section positions v must be strictly ascending "
                           "(spacing > 1e-6 m)")
        for name in ("phi", "slope", "banking"):
            arr = getattr(self, name)
            if arr is not None and arr.shape != (nu,):
                raise CrgError(f"CRG data: {name} must have shape ({nu},)")
        if self.fmt not in _FORMATS:
            raise CrgError(f"CRG data: format {self.fmt!r} not supported; use one of "
                           f"{', '.join(sorted(_FORMATS))}")

    @property
    def du(self) -> float:
        """Cross-section spacing [m]: ``REFERENCE_LINE_INCREMENT`` when the data came from a file
        (``u[1] - u[0]`` loses digits at large u), else ``u[1] - u[0]``."""
        return float(self.params.get("REFERENCE_LINE_INCREMENT", self.u[1] - self.u[0]))

    @property
    def where(self) -> str:
        """What error messages call this data set: the file, else ``"CRG data"``."""
        return self.source or "CRG data"
