r"""OpenCRG road files (ASCII ``LRFI`` / ``LDFI``): reader, writer, conversion to/from a road grid.

OpenCRG ("curved regular grid", ASAM; the format of the laser-scanned road the thesis drove its
virtual coach over, 3.5.1) stores heights on a grid along a reference line: ``u`` along it,
``v`` across it, **v positive to the left**, heights ``z(u, v)`` [m] relative to the reference
line. A file is plain text (ISO 8859-1) in sections, each opened by a line ``$KEYWORD`` and closed
by a line starting with ``$``:

* ``$CT`` — free comment text (mandatory, first).
* ``$ROAD_CRG`` — ``KEY = value`` road parameters; ``REFERENCE_LINE_INCREMENT`` (du) is required;
  ``REFERENCE_LINE_START_U`` (default 0), ``REFERENCE_LINE_END_U`` (checked against the row
  count), ``LONG_SECTION_V_RIGHT`` / ``_LEFT`` / ``_INCREMENT`` (for numbered long sections),
  ``REFERENCE_LINE_START_Z`` / ``REFERENCE_LINE_OFFSET_Z`` (added to the elevation),
  ``REFERENCE_LINE_START_PHI`` (first heading) are used; others are kept in :attr:`CrgData.params`.
* ``$KD_Definition`` — ``#:LRFI`` (10-character real fields, 8 per record) or ``#:LDFI``
  (20-character double fields, 4 per record) and one ``D:`` line per data column, in column
  order: ``D:reference line phi,rad`` (heading), ``D:reference line slope,m/m``,
  ``D:reference line banking,m/m``, ``D:long section at v = X,m`` (a long section at v = X) or
  ``D:long section N,m`` (the N-th long section, positions from the ``LONG_SECTION_V_*`` keys,
  centred on v = 0 when neither border is given). ``U:`` (virtual) lines are ignored.
* ``$ROAD_CRG_OPTS`` / ``$ROAD_CRG_MODS`` — kept as key/value text; modifiers are *not* applied
  (:func:`crg_to_road` refuses a file with modifiers rather than silently ignoring them).
* the data block (after ``$$$$``, or directly after the last header section): one cross section
  per row, each row wrapped into records of at most 8 (LRFI) / 4 (LDFI) fixed-width fields, every
  row starting on a new record. A field whose text starts with ``*`` is missing (NaN). Lines
  starting with ``*`` in the header are comments, ``!`` starts an inline comment.

Binary ``KRBI`` / ``KDBI`` data and ``$ROAD_CRG_FILE`` references are not supported (error).

Per row ``i`` the phi / slope values describe the segment from row ``i-1`` to ``i`` (the first
row's value is a placeholder): heading :math:`\varphi_0` = ``REFERENCE_LINE_START_PHI`` (or
:math:`\varphi_1`), reference elevation :math:`z_{ref,i} = z_{ref,i-1} + \mathrm{slope}_i\,du`,
banking :math:`b_i` (one per row, no placeholder) adds :math:`b_i v` (positive banking raises
the left side).

**Conversion to the road grid** (:func:`crg_to_road`): track coordinate ``s = u``, lateral
``y = -v`` (vehicle y is rightwards), columns reversed so that y ascends; surface height
``z + z_ref(u) + b(u) v + START_Z + OFFSET_Z``; missing values filled per cross section by linear
interpolation across v (constant beyond the outermost valid value); non-uniform v is resampled
linearly onto a uniform grid of the smallest v spacing; curvature ``dφ/du`` goes to
:attr:`RoadGrid.curvature`. :func:`road_to_crg` is the inverse (straight reference line unless the
grid has curvature; a closed loop's period is not stored — OpenCRG has no such flag).

**Precision.** The writer prints each value with the most digits its field holds: LRFI fixed-point
``%10.{8-k}f`` for a value with ``k`` integer digits (7 decimals = 0.1 µm for |z| < 10 m), LDFI
``%20.13e`` (14 significant digits, below the 15 that decimal → double → decimal preserves).
Reading a written file therefore returns exactly ``float(text)`` of each printed value, and
writing what was read reproduces the file byte for byte.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.vehicle.road import RoadGrid

CrgFormat = Literal["LRFI", "LDFI"]
_WIDTH: dict[str, int] = {"LRFI": 10, "LDFI": 20}
_PER_RECORD: dict[str, int] = {"LRFI": 8, "LDFI": 4}


class CrgError(CoachRigError):
    """Unreadable/unsupported OpenCRG file or invalid CRG data; the message names the file/line."""


@dataclass(frozen=True)
class CrgData:
    """Contents of an OpenCRG file (raw, before conversion to a road grid).

    Attributes:
        u: (n_u,) reference-line coordinate of each cross section [m], uniform.
        v: (n_v,) long-section positions [m], ascending, **positive left**.
        z: (n_u, n_v) heights relative to the reference line [m]; NaN = missing.
        phi: (n_u,) heading [rad] or ``None`` (straight); phi[0] is the start heading.
        slope: (n_u,) longitudinal slope [m/m] per segment or ``None``.
        banking: (n_u,) cross slope [m/m] or ``None``.
        comment: the ``$CT`` text.
        params: ``$ROAD_CRG`` values by upper-case key.
        options, modifiers: ``$ROAD_CRG_OPTS`` / ``$ROAD_CRG_MODS`` raw key/value strings.
        fmt: data format the file used / will be written in.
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
    modifiers: dict[str, str] = field(default_factory=dict)
    fmt: CrgFormat = "LRFI"

    def __post_init__(self) -> None:
        nu, nv = self.u.shape[0], self.v.shape[0]
        if self.z.shape != (nu, nv):
            raise CrgError(f"CRG data: z shape {self.z.shape} != (n_u, n_v) = ({nu}, {nv})")
        if nu < 2:
            raise CrgError("CRG data: need at least 2 cross sections")
        if nv > 1 and not np.all(np.diff(self.v) > 0):
            raise CrgError("CRG data: long-section positions v must be strictly ascending")
        for name in ("phi", "slope", "banking"):
            arr = getattr(self, name)
            if arr is not None and arr.shape != (nu,):
                raise CrgError(f"CRG data: {name} must have shape ({nu},)")
        if self.fmt not in _WIDTH:
            raise CrgError(f"CRG data: format {self.fmt!r} not supported; use LRFI or LDFI")

    @property
    def du(self) -> float:
        """Cross-section spacing [m]."""
        return float(self.u[1] - self.u[0])


# --------------------------------------------------------------------------------------------
# number formatting
# --------------------------------------------------------------------------------------------
def format_value(x: float, fmt: CrgFormat = "LRFI") -> str:
    """Fixed-width text of ``x`` for ``fmt`` (see module docstring); NaN -> ``*missing*``."""
    w = _WIDTH[fmt]
    if not math.isfinite(x):
        return "*missing*".rjust(w)
    if fmt == "LDFI":
        if x != 0.0 and abs(x) < 1e-99:
            x = 0.0
        return f"{x:{w}.13e}"
    k = max(1, math.floor(math.log10(abs(x))) + 1) if x != 0.0 else 1
    if k <= 7:
        text = f"{x:{w}.{8 - k}f}"
        if len(text) == w:
            return text
    return f"{x:{w}.3e}"


def quantize(values: np.ndarray, fmt: CrgFormat = "LRFI") -> np.ndarray:
    """``values`` as a reader of a ``fmt`` file sees them: ``float(format_value(x))``."""
    flat = [float(format_value(float(x), fmt)) if math.isfinite(x) else math.nan
            for x in np.asarray(values, float).ravel()]
    return np.array(flat).reshape(np.shape(values))


def _parse_field(text: str) -> float:
    t = text.strip()
    if not t:
        raise ValueError("empty field")
    if t.startswith("*"):
        return math.nan
    return float(t)


# --------------------------------------------------------------------------------------------
# reader
# --------------------------------------------------------------------------------------------
_V_AT = re.compile(r"^long section at v\s*=\s*([-+0-9.eE]+)$", re.IGNORECASE)
_V_NUM = re.compile(r"^long section\s+(\d+)$", re.IGNORECASE)


def _strip_inline(line: str) -> str:
    return line.split("!", 1)[0].rstrip()


def read_crg(path: str | Path) -> CrgData:
    """Read an ASCII OpenCRG file (LRFI/LDFI); :class:`CrgError` names the file and line."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise CrgError(f"{p}: cannot read CRG file ({exc.strerror or exc})") from None
    section: str | None = None
    seen: set[str] = set()
    comment: list[str] = []
    params: dict[str, float] = {}
    opts: dict[str, str] = {}
    mods: dict[str, str] = {}
    fmt = "KRBI"  # OpenCRG default when no #: line is given
    channels: list[tuple[str, float | int | None]] = []
    data_start = None
    for ln, raw in enumerate(lines, start=1):
        if section is None and "KD_DEFINITION" in seen and not raw.startswith("$"):
            data_start = ln - 1
            break
        if raw.startswith("$$$$"):
            data_start = ln
            break
        if raw.startswith("$"):
            key = _strip_inline(raw[1:]).strip().upper()
            if section is not None and not key:
                section = None
                continue
            if not key:
                continue
            if key in ("CT", "ROAD_CRG", "KD_DEFINITION", "ROAD_CRG_OPTS", "ROAD_CRG_MODS",
                       "ROAD_CRG_MPRO"):
                section = key
                seen.add(key)
                continue
            if key == "ROAD_CRG_FILE":
                raise CrgError(f"{p}:{ln}: $ROAD_CRG_FILE references are not supported")
            raise CrgError(f"{p}:{ln}: unknown CRG section ${key}")
        if section == "CT":
            comment.append(raw)
            continue
        if raw.startswith("*"):
            continue
        text = _strip_inline(raw).strip()
        if not text:
            continue
        if section in ("ROAD_CRG", "ROAD_CRG_OPTS", "ROAD_CRG_MODS", "ROAD_CRG_MPRO"):
            if "=" not in text:
                raise CrgError(f"{p}:{ln}: expected KEY = value in ${section}, got {text!r}")
            k, val = (s.strip() for s in text.split("=", 1))
            if section == "ROAD_CRG":
                try:
                    params[k.upper()] = float(val)
                except ValueError:
                    raise CrgError(f"{p}:{ln}: {k} = {val!r} is not a number") from None
            elif section == "ROAD_CRG_OPTS":
                opts[k.upper()] = val
            elif section == "ROAD_CRG_MODS":
                mods[k.upper()] = val
        elif section == "KD_DEFINITION":
            if text.startswith("#:"):
                fmt = text[2:].strip().upper()
            elif text.upper().startswith("U:"):
                continue
            elif text.upper().startswith("D:"):
                channels.append(_channel(text[2:], p, ln))
            else:
                raise CrgError(f"{p}:{ln}: unexpected line in $KD_Definition: {text!r}")
        else:
            raise CrgError(f"{p}:{ln}: text outside any section: {text!r}")
    if "KD_DEFINITION" not in seen or not channels:
        raise CrgError(f"{p}: no $KD_Definition channel definitions (D: lines)")
    if fmt not in _WIDTH:
        raise CrgError(f"{p}: data format {fmt} not supported (only ASCII LRFI and LDFI)")
    if "REFERENCE_LINE_INCREMENT" not in params:
        raise CrgError(f"{p}: $ROAD_CRG lacks the mandatory REFERENCE_LINE_INCREMENT")
    rows = _read_rows(lines[data_start:] if data_start is not None else [], len(channels), fmt,
                      p, (data_start or len(lines)) + 1)
    return _assemble(rows, channels, params, comment, opts, mods, fmt, p)  # type: ignore[arg-type]


def _channel(label: str, p: Path, ln: int) -> tuple[str, float | int | None]:
    name = label.split(",", 1)[0].strip()
    low = re.sub(r"\s+", " ", name.lower())
    if low == "reference line phi":
        return ("phi", None)
    if low == "reference line slope":
        return ("slope", None)
    if low == "reference line banking":
        return ("banking", None)
    m = _V_AT.match(name)
    if m:
        try:
            return ("v_at", float(m.group(1)))
        except ValueError:
            raise CrgError(f"{p}:{ln}: bad long-section position in {label!r}") from None
    m = _V_NUM.match(name)
    if m:
        return ("v_num", int(m.group(1)))
    return ("ignored", None)


def _read_rows(lines: list[str], nch: int, fmt: str, p: Path, first_ln: int) -> np.ndarray:
    w, per = _WIDTH[fmt], _PER_RECORD[fmt]
    rows: list[list[float]] = []
    cur: list[float] = []
    for off, raw in enumerate(lines):
        line = raw.rstrip("\r\n")
        if not line.strip():
            continue
        m = min(per, nch - len(cur))
        fields = [line[k * w:(k + 1) * w] for k in range(m)]
        try:
            vals = [_parse_field(f) for f in fields]
            if line[m * w:].strip():
                raise ValueError("extra text")
        except ValueError:
            toks = line.split()
            try:
                if len(toks) != m:
                    raise ValueError(f"expected {m} values")
                vals = [_parse_field(t) for t in toks]
            except ValueError as exc:
                raise CrgError(f"{p}:{first_ln + off}: bad {fmt} data record ({exc}): "
                               f"{line[:40]!r}") from None
        cur.extend(vals)
        if len(cur) == nch:
            rows.append(cur)
            cur = []
    if cur:
        raise CrgError(f"{p}: truncated data: last row has {len(cur)} of {nch} values")
    if len(rows) < 2:
        raise CrgError(f"{p}: need at least 2 data rows, found {len(rows)}")
    return np.array(rows)


def _assemble(rows: np.ndarray, channels: list[tuple[str, float | int | None]],
              params: dict[str, float], comment: list[str], opts: dict[str, str],
              mods: dict[str, str], fmt: CrgFormat, p: Path) -> CrgData:
    kinds = [c[0] for c in channels]
    if "v_at" in kinds and "v_num" in kinds:
        raise CrgError(f"{p}: long sections given both by position and by number")
    cols = [i for i, k in enumerate(kinds) if k in ("v_at", "v_num")]
    if not cols:
        raise CrgError(f"{p}: no long-section channels (D:long section ...)")
    nv = len(cols)
    if "v_at" in kinds:
        v = np.array([float(channels[i][1]) for i in cols])  # type: ignore[arg-type]
    else:
        inc = params.get("LONG_SECTION_V_INCREMENT")
        if inc is None:
            if {"LONG_SECTION_V_RIGHT", "LONG_SECTION_V_LEFT"} <= params.keys() and nv > 1:
                inc = (params["LONG_SECTION_V_LEFT"] - params["LONG_SECTION_V_RIGHT"]) / (nv - 1)
            else:
                raise CrgError(f"{p}: numbered long sections need LONG_SECTION_V_INCREMENT")
        if "LONG_SECTION_V_RIGHT" in params:
            right = params["LONG_SECTION_V_RIGHT"]
        elif "LONG_SECTION_V_LEFT" in params:
            right = params["LONG_SECTION_V_LEFT"] - (nv - 1) * inc
        else:
            right = -0.5 * (nv - 1) * inc
        idx = np.array([int(channels[i][1]) for i in cols])  # type: ignore[arg-type]
        v = right + (idx - 1) * inc
    order = np.argsort(v)
    z = rows[:, cols][:, order]
    v = v[order]
    du = params["REFERENCE_LINE_INCREMENT"]
    if not du > 0:
        raise CrgError(f"{p}: REFERENCE_LINE_INCREMENT must be > 0, got {du}")
    u0 = params.get("REFERENCE_LINE_START_U", 0.0)
    nu = rows.shape[0]
    if "REFERENCE_LINE_END_U" in params:
        end = params["REFERENCE_LINE_END_U"]
        if abs(end - (u0 + (nu - 1) * du)) > 0.5 * du:
            raise CrgError(f"{p}: REFERENCE_LINE_END_U = {end} does not match {nu} rows of "
                           f"increment {du} from {u0}")
    u = u0 + du * np.arange(nu)

    def channel(kind: str) -> np.ndarray | None:
        if kind not in kinds:
            return None
        return rows[:, kinds.index(kind)].copy()

    phi = channel("phi")
    if phi is not None:
        phi[0] = params.get("REFERENCE_LINE_START_PHI", phi[1])
        if not np.all(np.isfinite(phi)):
            raise CrgError(f"{p}: reference line phi has missing values")
    slope = channel("slope")
    banking = channel("banking")
    try:
        return CrgData(u=u, v=v, z=z, phi=phi, slope=slope, banking=banking,
                       comment="\n".join(comment), params=params, options=opts, modifiers=mods,
                       fmt=fmt)
    except CrgError as exc:
        raise CrgError(f"{p}: {exc}") from None


# --------------------------------------------------------------------------------------------
# writer
# --------------------------------------------------------------------------------------------
def write_crg(path: str | Path, data: CrgData, fmt: CrgFormat | None = None) -> Path:
    """Write ``data`` as an ASCII OpenCRG file (``fmt`` default: ``data.fmt``); returns the path.

    Long sections are written by position (``D:long section at v = X,m``); phi/slope/banking
    channels only when present. Header values use Python's shortest round-trip repr.
    """
    fmt = fmt or data.fmt
    if fmt not in _WIDTH:
        raise CrgError(f"{path}: format {fmt!r} not supported; use LRFI or LDFI")
    out: list[str] = ["$CT"]
    out.extend(data.comment.splitlines() or ["written by coach_rig_ros.vehicle.crg"])
    out.append("$")
    out.append("$ROAD_CRG")
    hdr = {k: v for k, v in data.params.items()
           if k not in ("REFERENCE_LINE_START_U", "REFERENCE_LINE_END_U",
                        "REFERENCE_LINE_INCREMENT")}
    out.append(f"REFERENCE_LINE_START_U = {float(data.u[0])!r}")
    out.append(f"REFERENCE_LINE_END_U = {float(data.u[-1])!r}")
    out.append(f"REFERENCE_LINE_INCREMENT = {data.du!r}")
    if data.phi is not None:
        hdr["REFERENCE_LINE_START_PHI"] = float(data.phi[0])
    out.extend(f"{k} = {float(v)!r}" for k, v in hdr.items())
    out.append("$")
    for title, block in (("ROAD_CRG_OPTS", data.options), ("ROAD_CRG_MODS", data.modifiers)):
        if block:
            out.append(f"${title}")
            out.extend(f"{k} = {v}" for k, v in block.items())
            out.append("$")
    out.append("$KD_Definition")
    out.append(f"#:{fmt}")
    cols: list[np.ndarray] = []
    for name, arr, per_segment in (("phi,rad", data.phi, True),
                                   ("slope,m/m", data.slope, True),
                                   ("banking,m/m", data.banking, False)):
        if arr is not None:
            out.append(f"D:reference line {name}")
            col = np.asarray(arr, float).copy()
            if per_segment:
                col[0] = math.nan  # first-row placeholder (segment values start at row 1)
            cols.append(col)
    for j, vj in enumerate(data.v):
        out.append(f"D:long section at v = {float(vj)!r},m")
        cols.append(data.z[:, j])
    out.append("$")
    out.append("$$$$")
    out.extend(_format_rows(np.column_stack(cols), fmt))
    p = Path(path)
    try:
        p.write_text("\n".join(out) + "\n", encoding="latin-1")
    except OSError as exc:
        raise CrgError(f"{p}: cannot write CRG file ({exc.strerror or exc})") from None
    return p


def _format_rows(table: np.ndarray, fmt: CrgFormat) -> list[str]:
    """Data records of ``table`` (rows = cross sections), identical to :func:`format_value`.

    Rows whose values all take the common format (LRFI ``%10.7f`` for |x| < 9, LDFI ``%20.13e``
    for finite x) are printed with one %-template per row; the others value by value.
    """
    per = _PER_RECORD[fmt]
    nch = table.shape[1]
    one = "%10.7f" if fmt == "LRFI" else "%20.13e"
    template = "\n".join(one * min(per, nch - k) for k in range(0, nch, per))
    with np.errstate(invalid="ignore"):
        a = np.abs(table)
        fast = np.all(np.isfinite(table), axis=1)
        fast &= np.all(a < 9.0, axis=1) if fmt == "LRFI" else np.all((a == 0) | (a > 1e-99),
                                                                    axis=1)
    lines: list[str] = []
    for row, ok in zip(table.tolist(), fast.tolist(), strict=True):
        if ok:
            lines.append(template % tuple(row))
        else:
            texts = [format_value(float(x), fmt) for x in row]
            lines.append("\n".join("".join(texts[k:k + per]) for k in range(0, nch, per)))
    return lines


# --------------------------------------------------------------------------------------------
# conversion
# --------------------------------------------------------------------------------------------
def crg_to_road(data: CrgData, name: str = "") -> RoadGrid:
    """Road grid (s = u, y = -v) of a CRG data set (see module docstring)."""
    if data.modifiers:
        raise CrgError(f"CRG {name!r}: $ROAD_CRG_MODS ({', '.join(data.modifiers)}) are not "
                       "applied by this reader; apply them with the OpenCRG tools first")
    z = np.array(data.z, dtype=float)
    v = np.asarray(data.v, float)
    for i in range(z.shape[0]):
        ok = np.isfinite(z[i])
        if not ok.any():
            raise CrgError(f"CRG {name!r}: cross section {i} (u = {data.u[i]}) has no valid "
                           "heights")
        if not ok.all():
            z[i] = np.interp(v, v[ok], z[i, ok])
    du = data.du
    zref = np.zeros(z.shape[0])
    if data.slope is not None:
        sl = np.nan_to_num(data.slope.copy())
        sl[0] = 0.0
        zref = np.cumsum(sl * du)
    zref = zref + data.params.get("REFERENCE_LINE_START_Z", 0.0) + data.params.get(
        "REFERENCE_LINE_OFFSET_Z", 0.0)
    z = z + zref[:, None]
    if data.banking is not None:
        z = z + np.nan_to_num(data.banking)[:, None] * v[None, :]
    if v.shape[0] > 1:
        steps = np.diff(v)
        dv = float(np.round((v[-1] - v[0]) / (v.shape[0] - 1), 12))
        if not np.allclose(steps, dv, rtol=1e-9, atol=1e-12):
            dv = float(steps.min())
            nv = round((v[-1] - v[0]) / dv) + 1
            vu = v[0] + dv * np.arange(nv)
            z = np.array([np.interp(vu, v, row) for row in z])
            v = vu
    else:
        dv = 1.0
    y = -v[::-1]
    zg = np.ascontiguousarray(z[:, ::-1])
    if data.phi is not None:
        curv = np.gradient(np.unwrap(data.phi), du)
    else:
        curv = np.zeros(z.shape[0])
    return RoadGrid(z=zg, s0=float(data.u[0]), ds=du, y0=float(y[0]), dy=dv, curvature=curv,
                    name=name)


def road_to_crg(grid: RoadGrid, comment: str = "", fmt: CrgFormat = "LRFI") -> CrgData:
    """CRG data set of a road grid (inverse of :func:`crg_to_road`)."""
    u = grid.s
    v = np.round(-grid.y[::-1], 12) + 0.0  # + 0.0: no "-0.0" long section
    z = grid.z[:, ::-1].copy()
    phi = None
    if np.any(grid.curvature != 0.0):
        phi = np.concatenate([[0.0], np.cumsum(0.5 * (grid.curvature[1:] + grid.curvature[:-1])
                                               * grid.ds)])
    return CrgData(u=u, v=v, z=z, phi=phi, comment=comment or f"road {grid.name}", fmt=fmt)


def load_crg_road(path: str | Path) -> RoadGrid:
    """Read an OpenCRG file straight into a :class:`RoadGrid` (named after the file)."""
    p = Path(path)
    return crg_to_road(read_crg(p), name=p.stem)
