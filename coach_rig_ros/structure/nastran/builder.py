r"""From pyNastran's cards to this project's stiffness, mass and constraint equations.

:class:`_Builder` translates the cards of a read deck: shells and beams into
:class:`~coach_rig_ros.structure.shell.ShellSet` / :class:`~coach_rig_ros.structure.beam.BeamSet`
(assembled by :func:`coach_rig_ros.structure.nastran.model.import_bdf`), springs, CBUSH and
masses into sparse matrices, SPCs into fixed dof and rigid elements into rows of dependent dof.
Every card's translation shares the grid numbering, the unit scales (every quantity is
converted to SI on reading: length ``L``, mass ``m``, force ``m L / s²``), the grids' CD frames
and the ``file:line`` error of the card, so it is one class; for that reason alone this module
is longer than the project's ~600 lines: only the class, the card-field helpers it uses and the
two factors of its shells and beams are here.

**Supported cards** (anything else is refused by
:func:`coach_rig_ros.structure.nastran.deck._check_cards`; a supported card with an
unsupported feature is refused here, naming the card, its id and the file and line):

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
  :data:`LIBRARY_SHEAR_FACTORS`. Mass as Nastran's: lumped
  :func:`~coach_rig_ros.structure.nastran.mass._lumped_beam_mass`; coupled
  = this project's consistent beam mass, without polar inertia for CBAR
  (:func:`~coach_rig_ros.structure.nastran.mass._consistent_torsion_mass`; CBAR
  lumped/coupled and CBEAM lumped verified against F06s, CBEAM coupled not).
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

**Constraints.** RBE2: each dependent component of ``G_m`` follows the rigid motion of
``G_n``, ``u_m = u_n + θ_n × (x_m - x_n)``, ``θ_m = θ_n``. RBE3: the reference grid's
components ``REFC`` are rows of the weighted least-squares rigid fit of the independent grids'
motions, ``q_ref = (Bᵀ W B)^{-1} Bᵀ W u_ind`` with ``B`` the rigid map ``[[I, -S(r_i)], [0, I]]``
(rows of the listed components, ``r_i = x_i - x_ref``) and ``W`` the weights (rotational
components weighted by ``w L_c²``, ``L_c`` = mean distance to the independent grids). These
rows (:meth:`_Builder.rigid`) and the SPC'd dof (:meth:`_Builder.spc_dofs`) are eliminated by
:func:`coach_rig_ros.structure.nastran.model._transformation`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from coach_rig_ros.structure import beam as beammod
from coach_rig_ros.structure import shell as shellmod
from coach_rig_ros.structure.beam import BeamSet
from coach_rig_ros.structure.nastran.deck import UNITS, NastranImportError, _Locator
from coach_rig_ros.structure.shell import ShellSet, shell_set

LIBRARY_SHEAR_FACTORS: dict[str, float] = {"ROD": 0.9}
"""Shear-area factors ``K1 = K2`` that MSC Nastran's beam library gives PBARL/PBEAML shapes, as
far as verified here (ROD: 0.9, reproduces the beam_modes deck's bending frequencies to 5
digits). Other shapes are taken as rigid in shear (their Nastran factors are not known here:
slender members are unaffected, stocky ones come out a little stiff)."""

MID3_BLANK_SHEAR_FACTOR = 100.0
"""PSHELL with MID3 blank (Kirchhoff): transverse shear modulus = this x the MID2 shear modulus."""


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
