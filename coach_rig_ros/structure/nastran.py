r"""Nastran bulk-data import: an FE body from the CAE engineer's own model, read with pyNastran.

The deck is read by pyNastran (a library only: the cards' fields); stiffness and mass are built
here with this project's elements, in the conventions of :mod:`coach_rig_ros.structure.beam`:
node ``n`` = the n-th GRID in ascending id order, global dof ``6 n + c``, components
``(u_x, u_y, u_z, θ_x, θ_y, θ_z)`` in the **basic** (global) frame, SI units.

**Supported cards** (anything else is refused, naming the card, its id and the file and line;
the import stops, no card is ever dropped silently):

* GRID (``CP`` any coordinate system pyNastran can resolve; ``CD`` rectangular, or any where
  no component of the grid is referenced; ``PS`` permanent constraints), CORD1R, CORD2R
  (cylindrical/spherical systems only for ``CP``/unreferenced ``CD``).
* CQUAD4, CTRIA3 + PSHELL + MAT1 → :mod:`coach_rig_ros.structure.shell` (MITC4/QM6,
  MITC3/CST). PSHELL: ``MID1`` membrane, ``MID2`` + ``12I/T³`` bending, ``MID3`` + ``TS/T``
  transverse shear; ``MID3`` blank (Kirchhoff plate in Nastran) is approximated by a shear
  modulus 100 x that of ``MID2`` (error ``O((t/L)²/100)``). ``Z1/Z2`` are the strain-gauge
  surfaces. Corner thicknesses ``T1..T4`` (if given) are averaged; offsets ``ZOFFS`` refused.
* CBAR + PBAR/PBARL, CBEAM + PBEAM/PBEAML (prismatic only), CROD/CONROD + PROD →
  :mod:`coach_rig_ros.structure.beam` (Timoshenko). Nastran's element ``y`` axis lies in the
  plane of the orientation vector ``v`` (``X`` or ``G0``, ``OFFT`` = G.. or B..); ``I1`` bends
  in that plane (this project's ``I_z``), ``I2`` is ``I_y``; shear areas ``K1 A``, ``K2 A``
  (PBAR: blank = rigid in shear; PBEAM: default 1.0). Offsets ``WA/WB``, pin flags and
  ``I12`` ≠ 0 are refused. PBARL/PBEAML section constants are pyNastran's, shear factors
  :data:`LIBRARY_SHEAR_FACTORS`. Mass as Nastran's: lumped :func:`_lumped_beam_mass`; coupled
  = this project's consistent beam mass, without polar inertia for CBAR
  (:func:`_consistent_torsion_mass`; CBAR lumped/coupled and CBEAM lumped verified against
  F06s, CBEAM coupled not).
* CBUSH + PBUSH (``K``; ``B``/``GE`` damping is not a stiffness and is ignored): six
  uncoupled springs in the element frame (``CID``, or ``x`` along GA→GB with ``v``), acting at
  ``GA + S (GB - GA)`` rigidly linked to both grids; GB blank = grounded.
  CELAS1 (+ PELAS), CELAS2: scalar springs ``k (u_1 - u_2)²/2`` between grid components (in the
  grids' CD frames), grounded if a grid is blank; CMASS1 (+ PMASS), CMASS2 likewise for mass.
* CONM2: rigid offset mass (:func:`coach_rig_ros.structure.beam.point_mass_matrix`), offset
  and inertia in ``CID`` (``-1``: absolute basic position); inertia ``[[I11, -I21, -I31], …]``.
* RBE2, RBAR (independent end 123456), RBE3 (no UM): linear constraints, below.
  SPC/SPC1/SPCADD of the case control's ``SPC`` set.
* PARAM,WTMASS (scales the whole mass matrix) and PARAM,COUPMASS (> 0 → consistent mass,
  else Nastran's default lumped mass) are honoured; other PARAMs are listed as skipped.

Cards that carry no stiffness or mass (loads, solution and output control, aero, design) are
skipped and listed in :attr:`NastranModel.ignored`; see :data:`IGNORED_CARDS`. DMIG is skipped
only when the case control does not add it to the structure (no K2GG/M2GG/B2GG/K42GG).

**Units.** ``units="m-kg-s"`` (N, Pa) or ``"mm-t-s"`` (N, MPa, t/mm³); every quantity is
converted to SI on reading (length ``L``, mass ``m``, force ``m L / s²``). Frequencies of a
deck in another consistent unit set are unaffected by the choice.

**Constraints.** RBE2: each dependent component of ``G_m`` follows the rigid motion of
``G_n``, ``u_m = u_n + θ_n × (x_m - x_n)``, ``θ_m = θ_n``. RBE3: the reference grid's
components ``REFC`` are rows of the weighted least-squares rigid fit of the independent grids'
motions, ``q_ref = (Bᵀ W B)^{-1} Bᵀ W u_ind`` with ``B`` the rigid map ``[[I, -S(r_i)], [0, I]]``
(rows of the listed components, ``r_i = x_i - x_ref``) and ``W`` the weights (rotational
components weighted by ``w L_c²``, ``L_c`` = mean distance to the independent grids). Dependent
dof are eliminated by the transformation ``u = T u_a`` (chains of rigid elements resolved by
substitution; a dof dependent twice, or both dependent and constrained, is refused), SPC'd dof
are removed, and dof without any stiffness (e.g. rotations of grids joined only by rods) are
removed automatically (like Nastran's AUTOSPC; listed in :attr:`NastranModel.auto_spc`).
``K_a = Tᵀ K T``, ``M_a = Tᵀ M T``.

**Entry points.** :func:`import_bdf` → :class:`NastranModel`; :func:`natural_frequencies`;
:func:`interface_nodes`, :func:`gauge_operators` (:class:`StrainGauge`: element id, Z1/Z2,
direction); :func:`nastran_flex_body` (Craig-Bampton :class:`FlexBody`); the YAML route
:class:`NastranBodyConfig` / :func:`load_nastran_body`; :func:`export_body_bdf` writes the
procedural beam body as bulk data.

pyNastran 1.4.1 (the current release) still calls ``np.in1d``, removed in NumPy 2.4; the alias
``np.in1d = np.isin`` is installed before importing it if missing.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.structure import beam as beammod
from coach_rig_ros.structure import shell as shellmod
from coach_rig_ros.structure.beam import BeamSet
from coach_rig_ros.structure.shell import ShellSet, shell_set
from coach_rig_ros.structure.threads import blas_threads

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

LIBRARY_SHEAR_FACTORS: dict[str, float] = {"ROD": 0.9}
"""Shear-area factors ``K1 = K2`` that MSC Nastran's beam library gives PBARL/PBEAML shapes, as
far as verified here (ROD: 0.9, reproduces the beam_modes deck's bending frequencies to 5
digits). Other shapes are taken as rigid in shear (their Nastran factors are not known here:
slender members are unaffected, stocky ones come out a little stiff)."""

MID3_BLANK_SHEAR_FACTOR = 100.0
"""PSHELL with MID3 blank (Kirchhoff): transverse shear modulus = this x the MID2 shear modulus."""

_AUTOSPC_RTOL = 1e-10
_DENSE_MAX = 600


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


# ------------------------------------------------------------------------------ locations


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


# ---------------------------------------------------------------------------------- model


@dataclass(frozen=True)
class StrainGauge:
    """A strain gauge on a shell element: element id, surface ``"Z1"``/``"Z2"`` and the
    in-plane direction, either ``angle_deg`` from the element x axis or a ``direction`` vector
    (basic frame, projected onto the element plane)."""

    name: str
    element_id: int
    surface: str
    angle_deg: float | None = None
    direction: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class NastranModel:
    """An imported FE body (SI units, basic frame, 6 dof per GRID in ascending id order).

    Attributes:
        source: the deck's path. units: unit system of the deck.
        grid_ids: (n,) GRID ids; xyz: (n, 3) positions [m].
        K, M: (6 n)² stiffness and mass (before constraints).
        T: (6 n, n_a) constraint transformation ``u = T u_a``; a_dofs: (n_a,) the global dof
            each column stands for (independent, unconstrained dof).
        shells: {3: tria ShellSet, 4: quad ShellSet}; shell_ids: {3: ids, 4: ids}.
        beams: BeamSet of all bars, beams and rods; beam_ids: their element ids;
            beam_types: their card names.
        mass_mode: "lumped" or "consistent". wtmass: PARAM,WTMASS applied.
        ignored: {card name: count} skipped cards. auto_spc: [(grid id, component 1..6)].
        n_rigid_constraints: number of dependent dof.
    """

    source: str
    units: str
    grid_ids: np.ndarray
    xyz: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    T: sp.csr_matrix
    a_dofs: np.ndarray
    shells: dict[int, ShellSet]
    shell_ids: dict[int, np.ndarray]
    beams: BeamSet
    beam_ids: np.ndarray
    beam_types: np.ndarray
    mass_mode: str
    wtmass: float
    ignored: dict[str, int] = field(default_factory=dict)
    auto_spc: tuple[tuple[int, int], ...] = ()
    n_rigid_constraints: int = 0

    @property
    def n_nodes(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def n_dof(self) -> int:
        return 6 * self.n_nodes

    def node_index(self, grid_id: int) -> int:
        k = int(np.searchsorted(self.grid_ids, grid_id))
        if k >= self.grid_ids.size or self.grid_ids[k] != grid_id:
            raise NastranImportError(f"{self.source}: no GRID {grid_id}")
        return k

    def reduced(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``K_a = Tᵀ K T`` and ``M_a = Tᵀ M T`` on the independent, unconstrained dof."""
        Tt = self.T.T.tocsr()
        return (Tt @ self.K @ self.T).tocsr(), (Tt @ self.M @ self.T).tocsr()

    @property
    def mass(self) -> float:
        r = np.zeros(self.n_dof)
        r[0::6] = 1.0
        return float(r @ (self.M @ r))


def _scal(v: Any, default: float = 0.0) -> float:
    if v is None:
        return default
    return float(v)


def _card_and_id(label: str) -> tuple[str, str]:
    """Card name and id of a label ``"<CARD> <id> ..."``."""
    card, ident = label.split()[:2]
    return card, ident


def _comps(c: Any) -> list[int]:
    """Nastran component string ('123456', '0', '' …) → 0-based components."""
    s = "" if c is None else str(c).strip()
    return sorted({int(ch) - 1 for ch in s if ch in "123456"})


class _Builder:
    def __init__(self, bdf: Any, path: Path, units: str, mass: str, spc_set: int | None,
                 loc: _Locator) -> None:
        self.bdf, self.path, self.loc = bdf, path, loc
        self.L, self.m = UNITS[units]
        self.F = self.m * self.L
        self.units = units
        self.grid_ids = np.array(sorted(bdf.nodes), dtype=np.int64)
        if self.grid_ids.size == 0:
            raise NastranImportError(f"{path}: the deck has no GRID")
        self.nid = {int(g): i for i, g in enumerate(self.grid_ids)}
        self.n = self.grid_ids.size
        self.xyz = np.array([bdf.nodes[int(g)].get_position() for g in self.grid_ids]) * self.L
        coup = bdf.params.get("COUPMASS")
        coupled = coup is not None and float(coup.values[0]) > 0
        self.lumped = (mass == "lumped") or (mass == "deck" and not coupled)
        wt = bdf.params.get("WTMASS")
        self.wtmass = float(wt.values[0]) if wt is not None else 1.0
        self.spc_set = spc_set
        self.cd_beta: dict[int, np.ndarray] = {}
        self.cd_curved: dict[int, str] = {}
        for g in self.grid_ids:
            node = bdf.nodes[int(g)]
            cd = int(node.cd or 0)
            if cd not in (0, -1):
                coord = bdf.coords[cd]
                if coord.type not in ("CORD2R", "CORD1R"):
                    # harmless unless a component of the grid is referenced (SPC, CELAS, …)
                    self.cd_curved[int(g)] = f"CD={cd} is {coord.type}"
                    continue
                self.cd_beta[int(g)] = np.asarray(coord.beta(), dtype=float)

    def frame(self, card: str, ident: Any, gid: Any) -> np.ndarray:
        """Rows = axes of the grid's displacement (CD) frame in basic; refused for a
        cylindrical/spherical CD, whose axes vary with position."""
        if int(gid) in self.cd_curved:
            self.fail(card, ident, f"refers to components of GRID {gid}, whose "
                      f"{self.cd_curved[int(gid)]}; only rectangular CD frames are supported")
        return self.cd_beta.get(int(gid), np.eye(3))

    def fail(self, card: str, ident: Any, msg: str) -> None:
        raise NastranImportError(f"{self.loc.where(card, ident, self.path)}: {card} {ident}: {msg}")

    def node(self, card: str, eid: Any, gid: Any) -> int:
        try:
            return self.nid[int(gid)]
        except (KeyError, TypeError, ValueError):
            self.fail(card, eid, f"refers to GRID {gid}, which does not exist")
            raise  # pragma: no cover

    def coord_beta(self, card: str, eid: Any, cid: int) -> np.ndarray:
        if cid in (0, -1):
            return np.eye(3)
        if cid not in self.bdf.coords:
            self.fail(card, eid, f"refers to coordinate system {cid}, which does not exist")
        coord = self.bdf.coords[cid]
        if coord.type not in ("CORD2R", "CORD1R"):
            self.fail(card, eid, f"coordinate system {cid} is {coord.type}; only rectangular "
                      "systems are supported here")
        return np.asarray(coord.beta(), dtype=float)

    def material(self, card: str, ident: Any, mid: Any) -> Any:
        if mid is None or int(mid) == 0:
            return None
        mat = self.bdf.materials.get(int(mid))
        if mat is None:
            self.fail(card, ident, f"refers to material {mid}, which does not exist")
        if mat.type != "MAT1":
            self.fail(mat.type, mat.mid, "unsupported material card (only MAT1)")
        return mat

    # ------------------------------------------------------------------ shells
    def shells(self) -> tuple[dict[int, ShellSet], dict[int, np.ndarray]]:
        sets: dict[int, ShellSet] = {}
        ids: dict[int, np.ndarray] = {}
        for kind, name in ((4, "CQUAD4"), (3, "CTRIA3")):
            els = [e for e in self.bdf.elements.values() if e.type == name]
            els.sort(key=lambda e: e.eid)
            rows: dict[str, list[float]] = {k: [] for k in
                                           ("t", "E", "nu", "rho", "nsm", "br", "Gs", "ts", "z1",
                                            "z2")}
            conn = []
            for e in els:
                conn.append([self.node(name, e.eid, g) for g in e.nodes])
                if abs(_scal(e.zoffset)) > 0:
                    self.fail(name, e.eid, "offset ZOFFS is not supported")
                p = self.bdf.properties.get(int(e.pid))
                if p is None:
                    self.fail(name, e.eid, f"refers to property {e.pid}, which does not exist")
                if p.type != "PSHELL":
                    self.fail(p.type, p.pid, f"property of {name} {e.eid} is not supported "
                              "(only PSHELL)")
                if p.mid4 not in (None, 0):
                    self.fail("PSHELL", p.pid, "membrane-bending coupling MID4 not supported")
                m1 = self.material("PSHELL", p.pid, p.mid1)
                m2 = self.material("PSHELL", p.pid, p.mid2)
                m3 = self.material("PSHELL", p.pid, p.mid3)
                base = m1 if m1 is not None else m2
                if base is None:
                    self.fail("PSHELL", p.pid, "has neither MID1 nor MID2")
                if m1 is not None and m2 is not None and (m1.e != m2.e or m1.nu != m2.nu):
                    self.fail("PSHELL", p.pid, "different MID1 and MID2 materials are not "
                              "supported")
                corner = [getattr(e, f"T{k}") for k in range(1, kind + 1)]
                given = [float(c) for c in corner if c is not None]
                t = (np.mean(given) if given else _scal(p.t)) * self.L
                if not t > 0:
                    self.fail("PSHELL", p.pid, "thickness must be > 0")
                E = base.e * self.F / self.L**2
                nu = float(base.nu)
                G2 = (m2.g if m2 is not None else base.g) * self.F / self.L**2
                if m2 is None:
                    br, Gs = 0.0, 0.0
                elif m3 is None:
                    br, Gs = float(p.twelveIt3), MID3_BLANK_SHEAR_FACTOR * G2
                else:
                    br, Gs = float(p.twelveIt3), m3.g * self.F / self.L**2
                rows["t"].append(t)
                rows["E"].append(E)
                rows["nu"].append(nu)
                rows["rho"].append(_scal(base.rho) * self.m / self.L**3)
                rows["nsm"].append(_scal(p.nsm) * self.m / self.L**2)
                rows["br"].append(br)
                rows["Gs"].append(Gs)
                rows["ts"].append(_scal(p.tst, 0.833333))
                rows["z1"].append(_scal(p.z1, -0.5 * t / self.L) * self.L)
                rows["z2"].append(_scal(p.z2, 0.5 * t / self.L) * self.L)
            if not els:
                continue
            try:
                s = shell_set(np.array(conn), np.array(rows["t"]), np.array(rows["E"]),
                              np.array(rows["nu"]), np.array(rows["rho"]),
                              np.array(rows["nsm"]), np.array(rows["br"]), np.array(rows["Gs"]),
                              np.array(rows["ts"]), np.array(rows["z1"]), np.array(rows["z2"]))
            except shellmod.ShellError as exc:
                k = int(re.findall(r"\d+", str(exc))[0]) if re.findall(r"\d+", str(exc)) else 0
                self.fail(name, els[min(k, len(els) - 1)].eid, str(exc))
            sets[kind] = s
            ids[kind] = np.array([e.eid for e in els], dtype=np.int64)
        return sets, ids

    # ------------------------------------------------------------------- beams
    def _orientation(self, e: Any) -> np.ndarray:
        ga, gb = self.nid[int(e.ga)], self.nid[int(e.gb)]
        if e.g0 not in (None, 0):
            v = self.xyz[self.node(e.type, e.eid, e.g0)] - self.xyz[ga]
        else:
            v = np.asarray([_scal(x) for x in e.x], dtype=float)
            offt = str(getattr(e, "offt", "GGG") or "GGG")
            if offt[0] in "G1":  # "1": the old F = 1 flag, a vector in GA's system
                v = self.frame(e.type, e.eid, e.ga).T @ v
            elif offt[0] != "B":
                self.fail(e.type, e.eid, f"OFFT {offt!r} not supported")
        ex = self.xyz[gb] - self.xyz[ga]
        ez = np.cross(ex, v)
        if np.linalg.norm(ez) <= 1e-9 * np.linalg.norm(ex) * max(np.linalg.norm(v), 1e-300):
            self.fail(e.type, e.eid, "orientation vector is parallel to the axis (or zero)")
        return ez

    def beams(self) -> tuple[BeamSet, np.ndarray]:
        cols: dict[str, list[Any]] = {k: [] for k in ("conn", "orient", "E", "G", "rho", "A",
                                                      "Iy", "Iz", "J", "Asy", "Asz", "nsm")}
        ids: list[int] = []
        types: list[str] = []
        L2, L4 = self.L**2, self.L**4
        Pa = self.F / self.L**2
        for e in sorted((e for e in self.bdf.elements.values()
                         if e.type in ("CBAR", "CBEAM", "CROD", "CONROD")), key=lambda e: e.eid):
            name = e.type
            nodes = e.node_ids if name in ("CROD", "CONROD") else [e.ga, e.gb]
            conn = [self.node(name, e.eid, g) for g in nodes]
            if np.linalg.norm(self.xyz[conn[1]] - self.xyz[conn[0]]) <= 1e-12:
                self.fail(name, e.eid, f"zero length (grids {nodes[0]} and {nodes[1]} "
                          "coincide; use a CBUSH or CELAS)")
            if name in ("CBAR", "CBEAM"):
                for w in (e.wa, e.wb):
                    if w is not None and np.any(np.abs(np.asarray(w, dtype=float)) > 0):
                        self.fail(name, e.eid, "offsets WA/WB are not supported")
                if str(e.pa or 0) not in ("0", "") or str(e.pb or 0) not in ("0", ""):
                    self.fail(name, e.eid, "pin flags PA/PB are not supported")
                orient = self._orientation(e)
            else:
                ex = self.xyz[conn[1]] - self.xyz[conn[0]]
                trial = np.eye(3)[int(np.argmin(np.abs(ex)))]
                orient = np.cross(ex, trial)
            if name == "CONROD":
                mat = self.material(name, e.eid, e.mid)
                A, J, nsm = _scal(e.A), _scal(e.j), _scal(e.nsm)
                I1 = I2 = 0.0
                k1 = k2 = 0.0
            else:
                p = self.bdf.properties.get(int(e.pid))
                if p is None:
                    self.fail(name, e.eid, f"refers to property {e.pid}, which does not exist")
                want = {"CBAR": ("PBAR", "PBARL"), "CBEAM": ("PBEAM", "PBEAML"),
                        "CROD": ("PROD",)}[name]
                if p.type not in want:
                    self.fail(p.type, p.pid, f"property of {name} {e.eid} is not supported")
                mat = self.material(p.type, p.pid, p.mid)
                A, I1, I2, I12, J, nsm, k1, k2 = self._section(p)
                if abs(I12) > 1e-12 * max(I1, I2, 1e-300):
                    self.fail(p.type, p.pid, "product of inertia I12 ≠ 0 is not supported")
            if mat is None:
                self.fail(name, e.eid, "has no material")
            ids.append(e.eid)
            types.append(name)
            cols["conn"].append(conn)
            cols["orient"].append(orient)
            cols["E"].append(mat.e * Pa)
            cols["G"].append(mat.g * Pa)
            cols["rho"].append(_scal(mat.rho) * self.m / self.L**3)
            cols["A"].append(A * L2)
            cols["Iz"].append(I1 * L4)
            cols["Iy"].append(I2 * L4)
            cols["J"].append(J * L4)
            cols["Asy"].append(k1 * A * L2)
            cols["Asz"].append(k2 * A * L2)
            cols["nsm"].append(nsm * self.m / self.L)
        if not ids:
            self.beam_types = np.zeros(0, dtype="<U6")
            z = np.zeros(0)
            return BeamSet(conn=np.zeros((0, 2), np.int64), orient=np.zeros((0, 3)), E=z, G=z,
                           rho=z, A=z, Iy=z, Iz=z, J=z, Asy=z, Asz=z, nsm=z), np.zeros(0, np.int64)
        arr = {k: np.asarray(v, dtype=np.int64 if k == "conn" else float) for k, v in cols.items()}
        self.beam_types = np.asarray(types)
        return BeamSet(**arr), np.asarray(ids, dtype=np.int64)

    def _section(self, p: Any) -> tuple[float, ...]:
        """A, I1, I2, I12, J, nsm, K1, K2 (deck units; K = 0: rigid in shear)."""
        if p.type == "PROD":
            return _scal(p.A), 0.0, 0.0, 0.0, _scal(p.j), _scal(p.nsm), 0.0, 0.0
        if p.type == "PBAR":
            def shear_k(v: Any) -> float:
                x = _scal(v)
                return x if 0 < x < 1e7 else 0.0
            return (_scal(p.A), _scal(p.i1), _scal(p.i2), _scal(p.i12), _scal(p.j),
                    _scal(p.nsm), shear_k(p.k1), shear_k(p.k2))
        if p.type == "PBEAM":
            arrays = [np.atleast_1d(np.asarray(getattr(p, a), dtype=float))
                      for a in ("A", "i1", "i2", "i12", "j")]
            for a in arrays:
                if np.ptp(a) > 1e-9 * max(np.abs(a).max(), 1e-300):
                    self.fail("PBEAM", p.pid, "tapered sections are not supported")
            nsms = np.atleast_1d(np.asarray([_scal(x) for x in np.atleast_1d(p.nsm)]))
            return (float(arrays[0][0]), float(arrays[1][0]), float(arrays[2][0]),
                    float(arrays[3][0]), float(arrays[4][0]), float(nsms[0]),
                    _scal(p.k1, 1.0), _scal(p.k2, 1.0))
        # PBARL / PBEAML: pyNastran's section constants
        if p.type == "PBEAML" and len(p.dim) > 1:
            d = np.asarray(p.dim, dtype=float)
            if np.ptp(d, axis=0).max() > 1e-9 * np.abs(d).max():
                self.fail("PBEAML", p.pid, "tapered sections are not supported")
        nsm = float(np.atleast_1d(np.asarray(p.nsm, dtype=float))[0]) if p.nsm is not None else 0.
        k = LIBRARY_SHEAR_FACTORS.get(str(p.Type).upper(), 0.0)
        J = p.J()
        if J is None and p.type == "PBEAML":  # pyNastran 1.4.1 gives no J for PBEAML: ask its
            from pyNastran.bdf.cards.properties.bars import PBARL  # PBARL of the same shape
            J = PBARL(p.pid, p.mid, p.Type, list(np.asarray(p.dim, dtype=float)[0])).J()
        if J is None:
            self.fail(p.type, p.pid, f"no torsion constant for section {p.Type}")
        return (_scal(p.Area()), _scal(p.I11()), _scal(p.I22()), _scal(p.I12()), _scal(J),
                nsm, k, k)

    # ----------------------------------------------------------- springs, masses
    def _scalar(self, e: Any, value: float) -> tuple[np.ndarray, np.ndarray]:
        """CELAS/CMASS between two grid components (in their CD frames, blank = ground):
        ``value (u_1 - u_2)²/2`` with ``u_k = e_c · u(G_k)``; value in deck units, scaled by
        the component kind (translation or rotation)."""
        vec = np.zeros(6 * self.n)
        kinds = set()
        for g, c, sgn in ((e.nodes[0], e.c1, 1.0), (e.nodes[1], e.c2, -1.0)):
            if g in (None, 0):
                continue
            comp = _comps(c)
            if len(comp) != 1:
                self.fail(e.type, e.eid, f"component {c!r} must be one of 1..6")
            i = self.node(e.type, e.eid, g)
            beta = self.frame(e.type, e.eid, g)
            cc = comp[0]
            kinds.add(cc // 3)
            vec[6 * i + 3 * (cc // 3):6 * i + 3 * (cc // 3) + 3] += sgn * beta[cc % 3]
        if len(kinds) != 1:
            self.fail(e.type, e.eid, "couples a translation with a rotation (or has no grid)")
        if e.type.startswith("CELAS"):
            unit = self.F / self.L if kinds == {0} else self.F * self.L
        else:
            unit = self.m if kinds == {0} else self.m * self.L**2
        nz = np.flatnonzero(vec)
        return nz, value * unit * np.outer(vec[nz], vec[nz])

    def _value(self, e: Any, field: str, ptype: str) -> float:
        if e.type.endswith("2"):
            return float(getattr(e, field))
        p = self.bdf.properties.get(int(e.pid))
        if p is None or p.type != ptype:
            self.fail(e.type, e.eid, f"property {e.pid} is not a {ptype}")
        return float(getattr(p, field))

    def _collect(self, items: Iterable[tuple[np.ndarray, np.ndarray]]) -> sp.csr_matrix:
        n6 = 6 * self.n
        rows, cols, vals = [], [], []
        for dofs, k in items:
            rows.append(np.repeat(dofs, dofs.size))
            cols.append(np.tile(dofs, dofs.size))
            vals.append(k.ravel())
        if not rows:
            return sp.csr_matrix((n6, n6))
        return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(n6, n6)).tocsr()

    def springs(self) -> sp.csr_matrix:
        """Stiffness of CELAS1/CELAS2 and CBUSH."""
        items = []
        for e in sorted(self.bdf.elements.values(), key=lambda e: e.eid):
            if e.type in ("CELAS1", "CELAS2"):
                items.append(self._scalar(e, self._value(e, "k", "PELAS")))
            elif e.type == "CBUSH":
                items.append(self._cbush(e))
        return self._collect(items)

    def scalar_masses(self) -> sp.csr_matrix:
        """Mass of CMASS1/CMASS2."""
        return self._collect(self._scalar(c, self._value(c, "mass", "PMASS"))
                             for c in sorted(self.bdf.masses.values(), key=lambda c: c.eid)
                             if c.type in ("CMASS1", "CMASS2"))

    def _cbush(self, e: Any) -> tuple[np.ndarray, np.ndarray]:
        p = self.bdf.properties.get(int(e.pid))
        if p is None or p.type != "PBUSH":
            self.fail("CBUSH", e.eid, f"property {e.pid} is not a PBUSH")
        if p.mass not in (None, 0, 0.0):
            self.fail("PBUSH", p.pid, "mass M is not supported")
        if e.ocid not in (None, -1) or any(s not in (None, 0.0) for s in (e.si or [])):
            self.fail("CBUSH", e.eid, "spring offset OCID/S1..S3 is not supported")
        kk = [float(x) if x is not None else 0.0 for x in (p.Ki or [])] + [0.0] * 6
        kdiag = np.array(kk[:6]) * np.array([self.F / self.L] * 3 + [self.F * self.L] * 3)
        ga = self.node("CBUSH", e.eid, e.nodes[0])
        gb = None if e.nodes[1] in (None, 0) else self.node("CBUSH", e.eid, e.nodes[1])
        xa = self.xyz[ga]
        xb = self.xyz[gb] if gb is not None else xa
        if e.cid is not None and int(e.cid) >= 0:
            R = self.coord_beta("CBUSH", e.eid, int(e.cid))
        else:
            ex = xb - xa
            if np.linalg.norm(ex) <= 1e-12:
                self.fail("CBUSH", e.eid, "coincident or grounded grids need CID")
            if e.g0 not in (None, 0):
                v = self.xyz[self.node("CBUSH", e.eid, e.g0)] - xa
            else:
                if e.x is None or all(x is None for x in e.x):
                    self.fail("CBUSH", e.eid, "needs an orientation vector, G0 or CID")
                v = self.frame("CBUSH", e.eid, e.nodes[0]).T @ np.array(
                    [_scal(x) for x in e.x])
            ex = ex / np.linalg.norm(ex)
            ez = np.cross(ex, v)
            if np.linalg.norm(ez) <= 1e-9 * np.linalg.norm(v):
                self.fail("CBUSH", e.eid, "orientation vector parallel to GA-GB")
            ez /= np.linalg.norm(ez)
            R = np.stack([ex, np.cross(ez, ex), ez])
        s = _scal(e.s, 0.5)
        xp = xa + s * (xb - xa)

        def link(x: np.ndarray) -> np.ndarray:  # 6 dof of the node → 6 dof at the spring point
            r = xp - x
            Tn = np.eye(6)
            Tn[:3, 3:] = -beammod._skew(r[None])[0]
            return Tn

        R6 = np.zeros((6, 6))
        R6[:3, :3] = R6[3:, 3:] = R
        if gb is None:
            B = R6 @ -link(xa)
            dofs = 6 * ga + np.arange(6)
        else:
            B = R6 @ np.hstack([-link(xa), link(xb)])
            dofs = np.concatenate([6 * ga + np.arange(6), 6 * gb + np.arange(6)])
        return dofs, B.T @ np.diag(kdiag) @ B

    def masses(self) -> sp.csr_matrix:
        nodes, ms, offs, inert = [], [], [], []
        for c in sorted(self.bdf.masses.values(), key=lambda c: c.eid):
            if c.type in ("CMASS1", "CMASS2"):
                continue
            if c.type != "CONM2":
                self.fail(c.type, c.eid, "unsupported mass card")
            i = self.node("CONM2", c.eid, c.nid)
            cid = int(c.cid or 0)
            X = np.asarray(c.X, dtype=float) * self.L
            beta = np.eye(3) if cid == -1 else self.coord_beta("CONM2", c.eid, cid)
            if cid == -1:
                r = X - self.xyz[i]
            else:
                r = beta.T @ X
            I11, I21, I22, I31, I32, I33 = (float(x) for x in c.I)
            Il = np.array([[I11, -I21, -I31], [-I21, I22, -I32], [-I31, -I32, I33]])
            nodes.append(i)
            ms.append(float(c.mass) * self.m)
            offs.append(r)
            inert.append(beta.T @ Il @ beta * self.m * self.L**2)
        if not nodes:
            return sp.csr_matrix((6 * self.n, 6 * self.n))
        return beammod.point_mass_matrix(self.n, np.array(nodes), np.array(ms), np.array(offs),
                                         np.array(inert))

    # ------------------------------------------------------------- constraints
    def _basic_dofs(self, card: str, ident: Any, gid: Any, comps: list[int]) -> list[int]:
        """Basic dof equivalent to constraining components ``comps`` (0-based) of a grid in
        its CD frame: per block (translations, rotations) the components span a subspace,
        which must be spanned by basic axes (true for any set in an aligned frame, for all
        three, and e.g. for components 1, 2 of a frame rotated about z)."""
        i = self.node(card, ident, gid)
        if int(gid) not in self.cd_beta:
            self.frame(card, ident, gid)  # refuses a curvilinear CD
            return [6 * i + c for c in comps]
        beta = self.cd_beta[int(gid)]
        out = []
        for block in (0, 1):
            cs = [c - 3 * block for c in comps if c // 3 == block]
            if not cs:
                continue
            B = beta[cs]
            P = B.T @ np.linalg.solve(B @ B.T, B)
            axes = [k for k in range(3) if np.linalg.norm(P[:, k] - np.eye(3)[k]) < 1e-9]
            if len(axes) != len(cs):
                self.fail(card, ident, f"components {[c + 3 * block + 1 for c in cs]} of GRID "
                          f"{gid} in its CD frame are not along basic axes")
            out += [6 * i + 3 * block + k for k in axes]
        return sorted(out)

    def spc_dofs(self) -> set[int]:
        fixed: set[int] = set()
        for g in self.grid_ids:
            ps = self.bdf.nodes[int(g)].ps
            if ps not in (None, "", 0, "0"):
                fixed.update(self._basic_dofs("GRID", g, g, _comps(ps)))
        sid = self.spc_set
        if sid is None:
            return fixed
        todo, seen = [sid], set()
        while todo:
            s = todo.pop()
            if s in seen:
                continue
            seen.add(s)
            found = False
            for add in self.bdf.spcadds.get(s, []):
                todo += [int(x) for x in add.sets]
                found = True
            for card in self.bdf.spcs.get(s, []):
                found = True
                if card.type == "SPC1":
                    for g in card.nodes:
                        fixed.update(self._basic_dofs("SPC1", s, g, _comps(card.components)))
                elif card.type == "SPC":
                    for g, c, d in zip(card.nodes, card.components, card.enforced, strict=True):
                        if d not in (None, 0, 0.0):
                            self.fail("SPC", s, f"enforced displacement {d} at GRID {g} is not "
                                      "supported")
                        fixed.update(self._basic_dofs("SPC", s, g, _comps(c)))
                else:
                    self.fail(card.type, s, "unsupported constraint card")
            if not found:
                raise NastranImportError(f"{self.path}: SPC set {s} is selected but not defined")
        return fixed

    def rigid(self) -> dict[int, tuple[str, dict[int, float]]]:
        """dependent dof → (element label, {independent dof: coefficient})."""
        dep: dict[int, tuple[str, dict[int, float]]] = {}

        def put(label: str, d: int, row: dict[int, float]) -> None:
            if d in dep:
                raise NastranImportError(
                    f"{self.loc.where(*_card_and_id(label), self.path)}: {label}: dof "
                    f"{d % 6 + 1} of GRID {self.grid_ids[d // 6]} is already dependent in "
                    f"{dep[d][0]}")
            dep[d] = (label, row)

        for r in sorted(self.bdf.rigid_elements.values(), key=lambda r: r.eid):
            label = f"{r.type} {r.eid}"
            if r.type == "RBE2":
                self._no_cd(r.type, r.eid, [r.gn, *r.Gmi])
                n = self.node("RBE2", r.eid, r.gn)
                for g in r.Gmi:
                    m = self.node("RBE2", r.eid, g)
                    self._rigid_link(label, put, n, m, _comps(r.cm))
            elif r.type == "RBAR":
                self._no_cd(r.type, r.eid, [r.ga, r.gb])
                cna, cnb, cma, cmb = (_comps(x) for x in (r.cna, r.cnb, r.cma, r.cmb))
                if cna == list(range(6)) and not cnb and not cma:
                    n, m, cm = r.ga, r.gb, cmb or list(range(6))
                elif cnb == list(range(6)) and not cna and not cmb:
                    n, m, cm = r.gb, r.ga, cma or list(range(6))
                else:
                    self.fail("RBAR", r.eid, "only an RBAR with all six independent components "
                              "at one end is supported")
                self._rigid_link(label, put, self.node("RBAR", r.eid, n),
                                 self.node("RBAR", r.eid, m), cm)
            elif r.type == "RBE3":
                if r.Gmi:
                    self.fail("RBE3", r.eid, "UM (moved dependency) is not supported")
                self._rbe3(r, label, put)
            else:
                self.fail(r.type, r.eid, "unsupported rigid element")
        return dep

    def _no_cd(self, card: str, eid: Any, grids: Iterable[Any]) -> None:
        for g in grids:
            if int(g) in self.cd_beta or int(g) in self.cd_curved:
                self.fail(card, eid, f"GRID {g} has a CD frame; rigid elements need CD = 0")

    def _rigid_link(self, label: str, put: Any, n: int, m: int, comps: list[int]) -> None:
        r = self.xyz[m] - self.xyz[n]
        Tn = np.eye(6)
        Tn[:3, 3:] = -beammod._skew(r[None])[0]
        for c in comps:
            row = {6 * n + j: float(Tn[c, j]) for j in range(6) if Tn[c, j] != 0.0}
            put(label, 6 * m + c, row)

    def _rbe3(self, r: Any, label: str, put: Any) -> None:
        ref = self.node("RBE3", r.eid, r.refgrid)
        grids = [g for group in r.Gijs for g in group]
        self._no_cd("RBE3", r.eid, [r.refgrid, *grids])
        idx = [self.node("RBE3", r.eid, g) for g in grids]
        Lc = float(np.mean(np.linalg.norm(self.xyz[idx] - self.xyz[ref], axis=1))) if idx else 0.
        Brows, w, cols = [], [], []
        for wt, comp, group in zip(r.weights, r.comps, r.Gijs, strict=True):
            for g in group:
                i = self.node("RBE3", r.eid, g)
                rr = self.xyz[i] - self.xyz[ref]
                Bi = np.eye(6)
                Bi[:3, 3:] = -beammod._skew(rr[None])[0]
                for c in _comps(comp):
                    Brows.append(Bi[c])
                    w.append(float(wt) * (1.0 if c < 3 else max(Lc, 1e-300) ** 2))
                    cols.append(6 * i + c)
        B = np.array(Brows)
        W = np.array(w)
        A = B.T @ (W[:, None] * B)
        if B.size == 0 or np.linalg.cond(A) > 1e12:
            self.fail("RBE3", r.eid, "the independent grids do not determine the reference "
                      "grid's motion (too few, or collinear)")
        H = np.linalg.solve(A, B.T * W[None, :])
        for c in _comps(r.refc):
            row: dict[int, float] = {}
            for j, dof in enumerate(cols):
                if H[c, j] != 0.0:
                    row[dof] = row.get(dof, 0.0) + float(H[c, j])
            put(label, 6 * ref + c, row)


def _consistent_torsion_mass(xyz: np.ndarray, beams: BeamSet,
                             select: np.ndarray) -> sp.csr_matrix:
    """The polar-inertia part ``ρ (I_y + I_z) L / 6 [[2, 1], [1, 2]] ⊗ e_x e_xᵀ`` of the
    consistent beam mass for the ``select``-ed members. Nastran's coupled CBAR mass has no
    polar inertia (pt145: with it, the torsion-coupled modes came out 0.01-0.03 % low; without
    it they match the F06 to its digits), so it is subtracted for CBAR; CBEAM keeps it."""
    n = xyz.shape[0]
    sel = np.flatnonzero(select)
    d = xyz[beams.conn[sel, 1]] - xyz[beams.conn[sel, 0]]
    L = np.linalg.norm(d, axis=1)
    ex = d / L[:, None]
    jp = beams.rho[sel] * (beams.Iy[sel] + beams.Iz[sel]) * L / 6.0
    rows, cols, vals = [], [], []
    for i in range(2):
        for j in range(2):
            c = (2.0 if i == j else 1.0) * jp[:, None, None] * np.einsum("ei,ej->eij", ex, ex)
            r = 6 * beams.conn[sel, i][:, None] + 3 + np.arange(3)
            q = 6 * beams.conn[sel, j][:, None] + 3 + np.arange(3)
            rows.append(np.broadcast_to(r[:, :, None], c.shape).ravel())
            cols.append(np.broadcast_to(q[:, None, :], c.shape).ravel())
            vals.append(c.ravel())
    if not sel.size:
        return sp.csr_matrix((6 * n, 6 * n))
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(6 * n, 6 * n)).tocsr()


def _lumped_beam_mass(xyz: np.ndarray, beams: BeamSet, torsion: np.ndarray) -> sp.csr_matrix:
    """Nastran's lumped mass of bars, beams and rods: half the member mass ``(ρ A + μ) L / 2``
    on each end's translations; for CBEAM also half the polar inertia ``ρ (I_y + I_z) L / 2``
    about the member axis (Nastran's lumped CBAR and CROD carry none; verified on the
    beam_modes deck, whose torsion mode needs it)."""
    n = xyz.shape[0]
    d = xyz[beams.conn[:, 1]] - xyz[beams.conn[:, 0]]
    L = np.linalg.norm(d, axis=1)
    ex = d / L[:, None]
    half = 0.5 * (beams.rho * beams.A + beams.nsm) * L
    jp = np.where(torsion, 0.5 * beams.rho * (beams.Iy + beams.Iz) * L, 0.0)
    blk = np.zeros((beams.n_elements, 6, 6))
    blk[:, [0, 1, 2], [0, 1, 2]] = half[:, None]
    blk[:, 3:, 3:] = jp[:, None, None] * np.einsum("ei,ej->eij", ex, ex)
    rows, cols, vals = [], [], []
    for end in (0, 1):
        dofs = 6 * beams.conn[:, end:end + 1] + np.arange(6)
        rows.append(np.broadcast_to(dofs[:, :, None], blk.shape).ravel())
        cols.append(np.broadcast_to(dofs[:, None, :], blk.shape).ravel())
        vals.append(blk.ravel())
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(6 * n, 6 * n)).tocsr()


def _transformation(n6: int, dep: Mapping[int, tuple[str, dict[int, float]]], fixed: set[int],
                    path: str) -> tuple[sp.csr_matrix, np.ndarray]:
    bad = sorted(set(dep) & fixed)
    if bad:
        d = bad[0]
        raise NastranImportError(f"{path}: {dep[d][0]}: dof {d % 6 + 1} of grid index {d // 6} "
                                 "is both dependent and constrained by an SPC")
    rows, cols, vals = list(range(n6)), list(range(n6)), [1.0] * n6
    depset = np.array(sorted(dep), dtype=np.int64)
    keep = np.ones(n6, bool)
    keep[depset] = False
    for d, (_, row) in dep.items():
        vals[d] = 0.0
        for j, c in row.items():
            rows.append(d)
            cols.append(j)
            vals.append(c)
    A = sp.coo_matrix((vals, (rows, cols)), shape=(n6, n6)).tocsc()
    A.eliminate_zeros()
    for _ in range(64):
        if depset.size == 0 or A[:, depset].nnz == 0:
            break
        A = (A @ A).tocsc()
        A.eliminate_zeros()
    else:
        raise NastranImportError(f"{path}: rigid elements form a dependency cycle")
    keep[np.fromiter(fixed, dtype=np.int64, count=len(fixed))] = False
    a = np.flatnonzero(keep)
    return A[:, a].tocsr(), a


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


def import_bdf(path: str | Path, units: str = "m-kg-s", mass: str = "deck",
               spc_set: int | str | None = "case", autospc: bool = True) -> NastranModel:
    """Read a Nastran bulk-data deck into a :class:`NastranModel` (module docstring).

    Args:
        path: the deck (INCLUDE files are followed).
        units: ``"m-kg-s"`` or ``"mm-t-s"``.
        mass: ``"deck"`` (lumped unless PARAM,COUPMASS > 0, as Nastran), ``"lumped"`` or
            ``"consistent"``.
        spc_set: ``"case"`` (the SPC set the case control selects, if any), an SPC set id, or
            None (only GRID PS).
        autospc: remove dof without stiffness (after constraints).
    """
    p = Path(path)
    if units not in UNITS:
        raise NastranImportError(f"{p}: units {units!r} not one of {sorted(UNITS)}")
    if mass not in ("deck", "lumped", "consistent"):
        raise NastranImportError(f"{p}: mass {mass!r} not one of deck, lumped, consistent")
    rd = _read(p)
    loc = _Locator(rd.files)
    ignored = _check_cards(rd.bdf, p, loc)
    sid = rd.spc_case if spc_set == "case" else spc_set
    b = _Builder(rd.bdf, p, units, mass, None if sid is None else int(sid), loc)
    shells, shell_ids = b.shells()
    beams, beam_ids = b.beams()
    n6 = 6 * b.n
    K = sp.csr_matrix((n6, n6))
    M = sp.csr_matrix((n6, n6))
    for s in shells.values():
        Ks, Ms = shellmod.assemble_shells(b.xyz, s, lumped=b.lumped)
        K, M = K + Ks, M + Ms
    if beams.n_elements:
        Kb, Mb = beammod.assemble_beams(b.xyz, beams)
        if b.lumped:
            Mb = _lumped_beam_mass(b.xyz, beams, b.beam_types == "CBEAM")
        else:
            Mb = Mb - _consistent_torsion_mass(b.xyz, beams, b.beam_types == "CBAR")
        K, M = K + Kb, M + Mb
    K = K + b.springs()
    M = (M + b.masses() + b.scalar_masses()) * b.wtmass
    fixed = b.spc_dofs()
    dep = b.rigid()
    T, a = _transformation(n6, dep, fixed, str(p))
    auto: list[tuple[int, int]] = []
    if autospc:
        Ka_diag = np.asarray(T.multiply(K @ T).sum(axis=0)).ravel()
        weak = np.zeros(a.size, bool)
        for block in (0, 1):
            sel = (a % 6) // 3 == block
            ref = float(np.max(np.abs(Ka_diag[sel]))) if np.any(sel) else 0.0
            weak |= sel & (np.abs(Ka_diag) <= _AUTOSPC_RTOL * max(ref, 1e-300))
        auto = [(int(b.grid_ids[d // 6]), int(d % 6 + 1)) for d in a[weak]]
        T, a = T[:, ~weak].tocsr(), a[~weak]
    return NastranModel(source=str(p), units=units, grid_ids=b.grid_ids, xyz=b.xyz, K=K.tocsr(),
                        M=M.tocsr(), T=T, a_dofs=a, shells=shells, shell_ids=shell_ids,
                        beams=beams, beam_ids=beam_ids, beam_types=b.beam_types,
                        mass_mode="lumped" if b.lumped else "consistent", wtmass=b.wtmass,
                        ignored=ignored, auto_spc=tuple(auto), n_rigid_constraints=len(dep))


# ------------------------------------------------------------------------- eigenvalues


def natural_frequencies(model: NastranModel, n_modes: int = 20,
                        sigma_hz: float | None = None) -> np.ndarray:
    """Lowest ``n_modes`` natural frequencies [Hz] of the constrained model, ``K_a φ = ω² M_a φ``.

    ``eigsh`` shift-invert about ``σ = -(2π f_σ)²`` (factorisable with rigid-body modes). The
    Lanczos accuracy of a mode degrades with the spread ``(ω² - σ) / |σ|`` between it and the
    rigid-body modes (a 6 kHz plate with a 1 Hz shift loses ~1e-4), so by default
    (``sigma_hz=None``) a first solve at 1 Hz is followed by one at 30 % of the lowest
    elastic frequency it found. Small models (≤ 600 dof) are solved densely. Round-off
    negative eigenvalues give 0."""
    Ka, Ma = model.reduced()
    n = Ka.shape[0]
    if n <= _DENSE_MAX:  # small models: dense shift-invert (ARPACK needs n >> k)
        sigma = -(2 * np.pi * (1.0 if sigma_hz is None else abs(sigma_hz))) ** 2
        A = np.linalg.solve((Ka - sigma * Ma).toarray(), Ma.toarray())
        mu = np.linalg.eigvals(A).real
        mu = np.sort(mu[mu > 1e-12 * max(float(np.abs(mu).max()), 1e-300)])[::-1]
        w2 = sigma + 1.0 / mu[:n_modes]
        return np.sqrt(np.clip(np.sort(w2), 0.0, None)) / (2 * np.pi)
    k = min(n_modes, n - 2)
    v0 = np.random.default_rng(12345).standard_normal(n)

    def solve(f_sigma: float) -> np.ndarray:
        sigma = -(2 * np.pi * f_sigma) ** 2
        try:
            with blas_threads():
                w2 = spla.eigsh(Ka.tocsc(), k=k, M=Ma.tocsc(), sigma=sigma, which="LM", v0=v0,
                                return_eigenvectors=False)
        except (RuntimeError, spla.ArpackError) as exc:
            raise NastranImportError(f"{model.source}: eigen-solution failed: {exc}") from None
        return np.sqrt(np.clip(np.sort(w2), 0.0, None)) / (2 * np.pi)

    if sigma_hz is not None:
        return solve(abs(sigma_hz))
    f = solve(1.0)
    elastic = f[f > 1.0]
    if elastic.size and 0.3 * elastic[0] > 3.0:
        f = solve(0.3 * float(elastic[0]))
    return f


# ------------------------------------------------------------- interface and gauges


def interface_nodes(model: NastranModel, grid_ids: Iterable[int]) -> np.ndarray:
    """Node indices of interface (attachment) GRIDs; each must keep all six dof independent
    and unconstrained (not dependent in a rigid element, not SPC'd), as a Craig-Bampton
    interface node must."""
    out = []
    a = set(model.a_dofs.tolist())
    for g in grid_ids:
        i = model.node_index(int(g))
        missing = [c + 1 for c in range(6) if 6 * i + c not in a]
        if missing:
            raise NastranImportError(f"{model.source}: interface GRID {g}: components "
                                     f"{missing} are dependent or constrained")
        out.append(i)
    if len(set(out)) != len(out):
        raise NastranImportError(f"{model.source}: interface GRIDs repeated")
    return np.asarray(out, dtype=np.int64)


def gauge_operators(model: NastranModel, gauges: Iterable[StrainGauge]) -> tuple[np.ndarray,
                                                                                 np.ndarray]:
    """Validate the gauges and return their strain rows ``S`` (n_g, 24) over the element's
    global dof ``dofs`` (n_g, 24) (triangles padded with zeros; strain = ``S · u[dofs]``)."""
    S_rows, D_rows = [], []
    names: set[str] = set()
    for g in gauges:
        if g.name in names:
            raise NastranImportError(f"{model.source}: gauge {g.name!r} defined twice")
        names.add(g.name)
        if g.surface not in ("Z1", "Z2"):
            raise NastranImportError(f"{model.source}: gauge {g.name!r}: surface {g.surface!r} "
                                     "must be Z1 or Z2")
        hit = None
        for kind, ids in model.shell_ids.items():
            rows = np.flatnonzero(ids == g.element_id)
            if rows.size:
                hit = (kind, int(rows[0]))
        if hit is None:
            raise NastranImportError(f"{model.source}: gauge {g.name!r}: element {g.element_id} "
                                     "is not a CQUAD4/CTRIA3 of the model")
        if (g.angle_deg is None) == (g.direction is None):
            raise NastranImportError(f"{model.source}: gauge {g.name!r}: give exactly one of "
                                     "angle_deg or direction")
        kind, k = hit
        s = model.shells[kind]
        R, _ = shellmod.element_frames(model.xyz, s.conn[k:k + 1])
        if g.direction is not None:
            d = np.asarray(g.direction, dtype=float)
            dx, dy = float(R[0, 0] @ d), float(R[0, 1] @ d)
            if np.hypot(dx, dy) <= 1e-6 * max(float(np.linalg.norm(d)), 1e-300):
                raise NastranImportError(f"{model.source}: gauge {g.name!r}: direction is "
                                         f"normal to element {g.element_id}")
            ang = np.arctan2(dy, dx)
        else:
            ang = np.deg2rad(float(g.angle_deg))  # type: ignore[arg-type]
        z = s.z1[k] if g.surface == "Z1" else s.z2[k]
        row = shellmod.surface_strain_operator(model.xyz, s, np.array([k]), np.array([z]),
                                               np.array([ang]))[0]
        dofs = beammod.element_dofs(s.conn[k:k + 1])[0]
        S_rows.append(np.pad(row, (0, 24 - row.size)))
        D_rows.append(np.pad(dofs, (0, 24 - dofs.size), constant_values=dofs[0]))
    if not S_rows:
        return np.zeros((0, 24)), np.zeros((0, 24), np.int64)
    return np.array(S_rows), np.array(D_rows, dtype=np.int64)


# ------------------------------------------------------------------ Craig-Bampton body


def _rigid_mass_properties(M: sp.csr_matrix,
                           xyz: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of gravity [m] and inertia about it [kg m²] from ``Rᵀ M R``."""
    R = beammod.rigid_body_modes(xyz)
    Mr = R.T @ (M @ R)
    mass = float(Mr[0, 0])
    S = Mr[:3, 3:] / mass
    cog = np.array([S[1, 2], S[2, 0], S[0, 1]])
    Rc = beammod.rigid_body_modes(xyz, cog)
    return mass, cog, (Rc.T @ (M @ Rc))[3:, 3:]


def nastran_flex_body(model: NastranModel, interface: Mapping[str, int] | Iterable[int],
                      options: Any = None,
                      gauges: Iterable[StrainGauge] = ()) -> Any:
    """Craig-Bampton :class:`~coach_rig_ros.structure.flexbody.FlexBody` of an imported body.

    The reduction is the project's own (:func:`coach_rig_ros.structure.craig_bampton.reduce`)
    applied to ``K_a, M_a`` with the a-set reordered so that the interface GRIDs' six dof come
    first (boundary ``0 … 6 k - 1``, whose rigid-body motions are those of the interface
    positions). Physical outputs go back through ``u = T u_a``: point modes at the interface
    GRIDs, gauge strain modes from :func:`gauge_operators`, gravity modes
    ``G_d = Ψ*ᵀ Tᵀ M r_d``; mass, CoG and inertia from the unreduced ``M``.

    Args:
        interface: ``{name: GRID id}`` or GRID ids (named ``"GRID<id>"``).
        options: :class:`~coach_rig_ros.structure.craig_bampton.CBOptions` (default ones).
        gauges: shell strain gauges.
    """
    import hashlib

    from coach_rig_ros.structure import craig_bampton as cb
    from coach_rig_ros.structure.flexbody import FlexBody

    if isinstance(interface, Mapping):
        names = list(interface)
        grids = [int(interface[k]) for k in names]
    else:
        grids = [int(g) for g in interface]
        names = [f"GRID{g}" for g in grids]
    nodes = interface_nodes(model, grids)
    gauges = tuple(gauges)
    S, D = gauge_operators(model, gauges)
    opts = options or cb.CBOptions()
    Ka, Ma = model.reduced()
    na = Ka.shape[0]
    bglob = (6 * nodes[:, None] + np.arange(6)).ravel()
    bpos = np.searchsorted(model.a_dofs, bglob)
    perm = np.concatenate([bpos, np.setdiff1d(np.arange(na), bpos)])
    inv = np.empty(na, dtype=np.int64)
    inv[perm] = np.arange(na)
    Kp = Ka[perm][:, perm].tocsr()
    Mp = Ma[perm][:, perm].tocsr()
    red = cb.reduce(Kp, Mp, np.arange(bpos.size), model.xyz[nodes], opts)
    nq = red.N.shape[1]
    point_modes = red.basis_rows(np.arange(bpos.size)).reshape(nodes.size, 6, nq)
    if S.shape[0]:
        Tg = model.T[D.ravel()].tocsr()
        cols = np.unique(Tg.indices)  # the a-set columns the gauge elements' dof depend on
        rows = Tg[:, cols] @ red.basis_rows(inv[cols])
        gauge_modes = np.einsum("gk,gkq->gq", S, rows.reshape(S.shape[0], S.shape[1], nq))
    else:
        gauge_modes = np.zeros((0, nq))
    grav = np.zeros((3, nq))
    b, i = red.boundary, red.interior
    for d in range(3):
        r = np.zeros(model.n_dof)
        r[d::6] = 1.0
        f = (model.T.T @ (model.M @ r))[perm]
        wt = np.concatenate([f[b] + red.Psi.T @ f[i], red.Phi.T @ f[i]])
        grav[d] = red.N.T @ wt
    mass, cog, inertia = _rigid_mass_properties(model.M, model.xyz)
    h = hashlib.sha256()
    for arr in (model.K.data, model.M.data, model.T.data, np.asarray(grids), S):
        h.update(np.ascontiguousarray(arr).tobytes())
    h.update(repr(opts).encode())
    return FlexBody(frequencies_hz=red.frequencies_hz, n_rigid=red.n_rigid,
                    point_names=tuple(names), point_xyz=model.xyz[nodes].copy(),
                    point_modes=point_modes, gauge_names=tuple(g.name for g in gauges),
                    gauge_strain_modes=gauge_modes, gravity_modes=grav, mass=mass, cog=cog,
                    inertia=inertia, n_fe_dof=model.n_dof, config_hash=h.hexdigest(),
                    n_interface=len(names))


# ------------------------------------------------------------------------------ report


def import_report(model: NastranModel, n_modes: int = 12) -> str:
    """``coach-rig model import`` text: sizes, elements, constraints, mass properties, skipped
    cards and the lowest natural frequencies of an imported body."""
    mass, cog, inertia = _rigid_mass_properties(model.M, model.xyz)
    f = natural_frequencies(model, n_modes=n_modes)
    n_q = model.shell_ids.get(4, np.zeros(0)).size
    n_t = model.shell_ids.get(3, np.zeros(0)).size
    kinds = {t: int((model.beam_types == t).sum()) for t in np.unique(model.beam_types)}
    lines = [
        f"deck:        {model.source}  (units {model.units}, {model.mass_mode} mass"
        f"{', WTMASS ' + format(model.wtmass, 'g') if model.wtmass != 1.0 else ''})",
        f"grids:       {model.n_nodes}   dof {model.n_dof}   independent dof {model.a_dofs.size}"
        f"   rigid-element dependent dof {model.n_rigid_constraints}",
        f"shells:      {n_q} CQUAD4, {n_t} CTRIA3"
        + ("   bars/beams/rods: " + ", ".join(f"{v} {k}" for k, v in kinds.items())
           if kinds else ""),
        f"mass:        {mass:.6g} kg   CoG ({cog[0]:.4g}, {cog[1]:.4g}, {cog[2]:.4g}) m",
        "inertia:     Ixx {:.5g}  Iyy {:.5g}  Izz {:.5g} kg m² (about the CoG)".format(
            *np.diag(inertia)),
        f"auto-SPC:    {len(model.auto_spc)} dof without stiffness removed"
        + (f" (first: GRID {model.auto_spc[0][0]} component {model.auto_spc[0][1]})"
           if model.auto_spc else ""),
        "skipped:     " + (", ".join(f"{k} x{v}" for k, v in model.ignored.items())
                           if model.ignored else "none"),
        "",
        f"{'mode':>5} {'frequency [Hz]':>15}",
    ]
    lines += [f"{k:5d} {fk:15.4f}" for k, fk in enumerate(f, 1)]
    return "\n".join(lines)


# ------------------------------------------------------------------------------ export


def export_body_bdf(body: Any, path: str | Path) -> Path:
    """Write the procedural beam body (:class:`~coach_rig_ros.structure.bodyinwhite.BodyModel`)
    as Nastran bulk data (SI: m, kg, s, N), written by pyNastran in large-field format.

    GRID ``n + 1`` = node ``n``; CBEAM ``e + 1`` with its own prismatic PBEAM ``e + 1`` (``I1``
    = this project's ``I_z``, ``I2`` = ``I_y``, ``K1 = A_sy/A``, ``K2 = A_sz/A``, 0 = rigid in
    shear when the body is built without shear deformation; NSM = the tuned non-structural mass
    per length; CBEAM rather than CBAR because Nastran's coupled CBAR mass has no polar
    inertia, which this project's consistent beam mass has) and one
    MAT1 per distinct ``(E, G, ρ)`` (region stiffness scales included); orientation vector
    ``X`` = the member's local ``y`` (Nastran's ``v`` spans the element x-y plane). The lumped
    masses are the difference ``M - M_beams``: the 6 x 6 block at each node is a rigid-body
    mass matrix ``[[m I, -m S(r)], [m S(r), J - m S(r)²]]`` and becomes one CONM2 with that
    ``m``, offset ``r`` and inertia ``J`` about its centre. PARAM,COUPMASS,1 selects the
    consistent mass this project uses; the attachment points are listed as comments
    (``$ attachment NAME GRID id``). Import with ``import_bdf(path)`` reproduces ``K`` and
    ``M``."""
    BDF = _bdf_class()
    beams = body.beams
    xyz = body.xyz
    shear = bool(body.config.shear_deformation)
    bdf = BDF(debug=None)
    bdf.add_param("COUPMASS", [1])
    for n, x in enumerate(xyz):
        bdf.add_grid(n + 1, [float(v) for v in x])
    mats: dict[tuple[float, float, float], int] = {}
    _, R = beammod.local_frames(xyz, beams.conn, beams.orient)
    for e in range(beams.n_elements):
        key = (float(beams.E[e]), float(beams.G[e]), float(beams.rho[e]))
        if key not in mats:
            mats[key] = len(mats) + 1
            bdf.add_mat1(mats[key], key[0], key[1], None, rho=key[2])
        A = float(beams.A[e])
        k1 = float(beams.Asy[e]) / A if shear and beams.Asy[e] > 0 else 0.0
        k2 = float(beams.Asz[e]) / A if shear and beams.Asz[e] > 0 else 0.0
        bdf.add_pbeam(e + 1, mats[key], [0.0], ["YES"], [A], [float(beams.Iz[e])],
                      [float(beams.Iy[e])], [0.0], [float(beams.J[e])],
                      nsm=[float(beams.nsm[e])], k1=k1, k2=k2)
        bdf.add_cbeam(e + 1, e + 1, [int(beams.conn[e, 0]) + 1, int(beams.conn[e, 1]) + 1],
                      [float(v) for v in R[e, 1]], None)
    _, Mb = beammod.assemble_beams(xyz, beams, shear=shear)
    Mp = (body.M - Mb).tocsr()
    eid = beams.n_elements
    for n in range(xyz.shape[0]):
        blk = Mp[6 * n:6 * n + 6, 6 * n:6 * n + 6].toarray()
        m = blk[0, 0]
        if m <= 1e-12 * max(body.mass, 1.0):
            continue
        S = blk[3:, :3] / m
        r = np.array([S[2, 1], S[0, 2], S[1, 0]])
        J = blk[3:, 3:] + m * (S @ S)
        eid += 1
        bdf.add_conm2(eid, n + 1, float(m), X=[float(v) for v in r],
                      I=[float(J[0, 0]), float(-J[1, 0]), float(J[1, 1]), float(-J[2, 0]),
                         float(-J[2, 1]), float(J[2, 2])])
    out = Path(path)
    bdf.write_bdf(str(out), size=16, is_double=False, enddata=True)
    notes = "".join(f"$ attachment {name} GRID {int(node) + 1}\n"
                    for name, node in zip(body.point_names, body.point_nodes, strict=True))
    out.write_text("$ coach_rig_ros body-in-white (SI: m, kg, s, N)\n" + notes + out.read_text())
    return out


# ------------------------------------------------------------------------ config route


@dataclass(frozen=True)
class GaugeConfig:
    """A shell strain gauge in a body YAML: element id, surface, direction (one of
    ``angle_deg`` from the element x axis or a basic-frame ``direction`` vector)."""

    element: int
    surface: Literal["Z1", "Z2"]
    angle_deg: float | None = None
    direction: tuple[float, float, float] | None = None

    def validate(self) -> None:
        if (self.angle_deg is None) == (self.direction is None):
            raise ValueError("give exactly one of angle_deg or direction")


@dataclass(frozen=True)
class NastranBodyConfig:
    """An imported body described in YAML (``coach-rig model import … --out body.yaml``).

    Attributes:
        deck: the bulk-data file, relative to the YAML file (or absolute).
        units: unit system of the deck. mass: deck / lumped / consistent (see
            :func:`import_bdf`).
        interface: Craig-Bampton interface points, name → GRID id.
        gauges: shell strain gauges, name → :class:`GaugeConfig`.
    """

    deck: str
    units: Literal["m-kg-s", "mm-t-s"] = "m-kg-s"
    mass: Literal["deck", "lumped", "consistent"] = "deck"
    interface: dict[str, int] = field(default_factory=dict)
    gauges: dict[str, GaugeConfig] = field(default_factory=dict)

    def strain_gauges(self) -> tuple[StrainGauge, ...]:
        return tuple(StrainGauge(name, g.element, g.surface, g.angle_deg, g.direction)
                     for name, g in self.gauges.items())


def load_nastran_body(path: str | Path) -> tuple[NastranModel, NastranBodyConfig]:
    """Read a body YAML (:class:`NastranBodyConfig`), import its deck and validate its
    interface GRIDs and gauges against the model (errors name the YAML or the deck)."""
    from coach_rig_ros import config as cfgmod

    p = Path(path)
    cfg = cfgmod.build(NastranBodyConfig, cfgmod.load_yaml(p), source=str(p))
    deck = Path(cfg.deck) if Path(cfg.deck).is_absolute() else p.parent / cfg.deck
    model = import_bdf(deck, units=cfg.units, mass=cfg.mass)
    interface_nodes(model, cfg.interface.values())
    gauge_operators(model, cfg.strain_gauges())
    return model, cfg


def write_nastran_body(path: str | Path, deck: str | Path, units: str = "m-kg-s",
                       mass: str = "deck", interface: Mapping[str, int] | None = None) -> Path:
    """Write a body YAML for ``deck`` (path stored relative to the YAML when possible)."""
    import os

    import yaml

    out = Path(path)
    d = Path(deck).resolve()
    try:
        rel = os.path.relpath(d, out.resolve().parent)
    except ValueError:  # another drive
        rel = str(d)
    doc: dict[str, Any] = {"deck": rel, "units": units, "mass": mass,
                           "interface": {k: int(v) for k, v in (interface or {}).items()},
                           "gauges": {}}
    out.write_text("# Nastran body for coach_rig_ros (coach-rig model import BODY.yaml)\n"
                   + yaml.safe_dump(doc, sort_keys=False))
    return out
