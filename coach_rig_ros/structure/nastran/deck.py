r"""The deck as pyNastran reads it: reading, the card check, where a card is (for errors).

:func:`_read` reads the deck (INCLUDEs followed; a file without ``CEND`` as a punch file) and
finds the SPC set the case control selects. :func:`_check_cards` sorts the cards: those of
:data:`SUPPORTED_CARDS` are built (:mod:`coach_rig_ros.structure.nastran.builder`); any other
card is refused, naming the card, its id and the file and line (:class:`_Locator`): the import
stops, no card is ever dropped silently.

Cards that carry no stiffness or mass (loads, solution and output control, aero, design) are
skipped and listed in :attr:`NastranModel.ignored`; see :data:`IGNORED_CARDS`. DMIG is skipped
only when the case control does not add it to the structure (no K2GG/M2GG/B2GG/K42GG).

pyNastran 1.4.1 (the current release) still calls ``np.in1d``, removed in NumPy 2.4; the alias
``np.in1d = np.isin`` is installed before importing it if missing (:func:`_bdf_class`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coach_rig_ros.errors import CoachRigError

UNITS: dict[str, tuple[float, float]] = {"m-kg-s": (1.0, 1.0), "mm-t-s": (1e-3, 1e3)}
"""Unit systems: (length [m], mass [kg]) of one deck unit; time is always seconds."""

SUPPORTED_CARDS = frozenset({
    "GRID", "CORD1R", "CORD2R", "CORD1C", "CORD2C", "CORD1S", "CORD2S",
    "CQUAD4", "CTRIA3", "PSHELL", "MAT1", "CBAR", "PBAR", "PBARL", "CBEAM", "PBEAM", "PBEAML",
    "CROD", "CONROD", "PROD", "CBUSH", "PBUSH", "CELAS1", "CELAS2", "PELAS", "CONM2",
    "CMASS1", "CMASS2", "PMASS",
    "RBE2", "RBE3", "RBAR", "SPC", "SPC1", "SPCADD", "PARAM",
})
"""Cards that are built into K, M or the constraints (cylindrical/spherical systems only as
GRID ``CP``)."""

IGNORED_CARDS = frozenset({
    "ENDDATA", "EIGRL", "EIGR", "EIGC", "EIGB", "SUPORT", "SUPORT1", "PLOTEL", "MAT4", "MAT5",
    "USET", "USET1", "MDLPRM", "EPOINT",
    "FORCE", "FORCE1", "FORCE2", "MOMENT", "MOMENT1", "MOMENT2", "PLOAD", "PLOAD1", "PLOAD2",
    "PLOAD4", "LOAD", "GRAV", "RFORCE", "SPCD", "DAREA", "DLOAD", "TLOAD1", "TLOAD2", "RLOAD1",
    "RLOAD2", "TABLED1", "TABLED2", "TABLED3", "TABLED4", "TABDMP1", "FREQ", "FREQ1", "FREQ2",
    "TSTEP", "TEMP", "TEMPD", "DTI", "NLPARM", "RANDPS", "TABRND1", "LSEQ",
    "AERO", "AEROS", "CAERO1", "PAERO1", "CAERO2", "PAERO2", "SPLINE1", "SPLINE2", "SPLINE4",
    "SPLINE5", "SET1", "SET2", "AEFACT", "AELIST", "AESTAT", "AESURF", "AECOMP", "MKAERO1",
    "MKAERO2", "FLFACT", "FLUTTER", "TRIM", "GUST", "MONPNT1", "MONDSP1",
    "DESVAR", "DVPREL1", "DVPREL2", "DVGRID", "DRESP1", "DRESP2", "DCONSTR", "DCONADD",
    "DSCREEN", "DOPTPRM", "DLINK", "DEQATN",
})
"""Cards without stiffness or mass (loads, solution/output control, aero, design data):
skipped, counted in :attr:`NastranModel.ignored`. Note that a deck's loads and damping tables
are therefore not imported."""


class NastranImportError(CoachRigError):
    """A bulk-data deck that cannot be imported (unsupported card or feature, bad reference)."""


def _bdf_class() -> Any:
    if not hasattr(np, "in1d"):
        np.in1d = np.isin  # type: ignore[attr-defined]  # pyNastran 1.4.1 uses the alias NumPy 2.4 removed
    try:
        from pyNastran.bdf.bdf import BDF
    except ImportError as exc:  # pragma: no cover - environment problem
        raise NastranImportError(f"pyNastran is required to read bulk data: {exc}") from None
    return BDF


class _Locator:
    """Finds ``file:line`` of a card by name and id in the deck's files (for error messages)."""

    def __init__(self, files: Iterable[str]) -> None:
        self.files = [Path(f) for f in files]
        self._index: dict[tuple[str, str], str] | None = None

    def _build(self) -> dict[tuple[str, str], str]:
        idx: dict[tuple[str, str], str] = {}
        for f in self.files:
            try:
                lines = f.read_text(errors="replace").splitlines()
            except OSError:
                continue
            for i, line in enumerate(lines, 1):
                if not line or line[0] in "$ +*\t":
                    continue
                if "," in line[:10]:
                    parts = [p.strip() for p in line.split(",")]
                elif line[:8].strip().endswith("*"):
                    parts = [line[:8].strip(), line[8:24].strip()]
                else:
                    parts = [line[:8].strip(), line[8:16].strip()]
                if len(parts) < 2:
                    continue
                name = parts[0].rstrip("*").upper()
                idx.setdefault((name, parts[1]), f"{f}:{i}")
        return idx

    def first(self, card: str) -> tuple[str, str] | None:
        """``(file:line, id)`` of the first card of this name, if any."""
        if self._index is None:
            self._index = self._build()
        hits = [(loc, ident) for (name, ident), loc in self._index.items() if name == card]
        return hits[0] if hits else None

    def where(self, card: str, ident: Any, default: str | Path) -> str:
        """``file:line`` of the card (the file of the deck that holds it), else ``default``."""
        if self._index is None:
            self._index = self._build()
        return self._index.get((card.upper(), str(ident)), str(default))


@dataclass(frozen=True)
class _Reader:
    bdf: Any
    files: tuple[str, ...]
    spc_case: int | None


def _read(path: Path) -> _Reader:
    if not path.is_file():
        raise NastranImportError(f"{path}: no such file")
    BDF = _bdf_class()
    bdf = BDF(debug=None)
    text = path.read_text(errors="replace")
    punch = re.search(r"^\s*CEND\b", text, re.IGNORECASE | re.MULTILINE) is None
    try:
        bdf.read_bdf(str(path), xref=True, punch=punch, validate=False)
    except Exception as exc:  # pyNastran raises many types; report the reason with the file
        reason = " ".join(str(exc).split())
        raise NastranImportError(f"{path}: pyNastran cannot read the deck: {reason}") from None
    spc_case = None
    ccd = getattr(bdf, "case_control_deck", None)
    if ccd is not None:  # the first subcase (or the global one) that selects an SPC set
        for _, sc in sorted(ccd.subcases.items(), key=lambda kv: (kv[0] == 0, kv[0])):
            if "SPC" in sc.params:
                spc_case = int(sc.params["SPC"][0])
                break
    return _Reader(bdf=bdf, files=tuple(bdf.active_filenames), spc_case=spc_case)


def _check_cards(bdf: Any, path: Path, loc: _Locator) -> dict[str, int]:
    ignored: dict[str, int] = {}
    for name, count in sorted(bdf.card_count.items()):
        if name in SUPPORTED_CARDS:
            continue
        if name in IGNORED_CARDS:
            ignored[name] = count
            continue
        if name == "DMIG" and not _dmig_structural(bdf):
            ignored[name] = count  # only aerodynamic (K2PP …) or unselected matrices
            continue
        ident = _first_id(bdf, name)
        if ident == "?":
            hit = loc.first(name)
            if hit is not None:
                ident = hit[1]
        raise NastranImportError(f"{loc.where(name, ident, path)}: unsupported card {name} "
                                 f"{ident} ({count} in the deck); the import stops rather than "
                                 "drop it")
    for key in sorted(bdf.params):
        if key not in ("WTMASS", "COUPMASS"):
            ignored[f"PARAM,{key}"] = 1
    used = {int(n.cp or 0) for n in bdf.nodes.values()} | {int(n.cd or 0)
                                                          for n in bdf.nodes.values()}
    for c in bdf.coords.values():  # non-rectangular systems serve only as GRID CP / CD
        if c.type not in ("CORD2R", "CORD1R") and c.cid != 0 and c.cid not in used:
            ignored[c.type] = ignored.get(c.type, 0) + 1
    return ignored


def _dmig_structural(bdf: Any) -> bool:
    """True if the case control adds a DMIG to the structural matrices (K2GG, M2GG, B2GG,
    K42GG); DMIG used only as K2PP/M2PP/B2PP (aerodynamic or extra points) or not selected
    leaves the structure alone."""
    ccd = getattr(bdf, "case_control_deck", None)
    if ccd is None:
        return False
    for sc in ccd.subcases.values():
        if any(k in sc.params for k in ("K2GG", "M2GG", "B2GG", "K42GG")):
            return True
    return False


def _first_id(bdf: Any, name: str) -> str:
    for store in ("elements", "properties", "materials", "rigid_elements", "masses", "coords",
                  "nodes", "mpcs", "spcs"):
        d = getattr(bdf, store, None)
        if not isinstance(d, dict):
            continue
        for k in sorted(d):
            v = d[k]
            items = v if isinstance(v, list) else [v]
            if any(getattr(x, "type", None) == name for x in items):
                return str(k)
    lines = getattr(bdf, "reject_lines", None) or []
    for card in lines:
        first = card[0] if isinstance(card, list) else str(card)
        parts = re.split(r"[,\s]+", str(first).strip())
        if parts and parts[0].upper().rstrip("*") == name and len(parts) > 1:
            return parts[1]
    return "?"
