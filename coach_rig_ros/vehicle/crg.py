r"""OpenCRG road files: reader (ASCII ``LRFI``/``LDFI``, binary ``KRBI``/``KDBI``/``LRBI``/
``LDBI``), writer (ASCII), reference line and surface as OpenCRG defines them, road grid.

OpenCRG ("curved regular grid", ASAM; the format of the laser-scanned road the thesis drove its
virtual coach over, 3.5.1) stores heights on a grid along a reference line: ``u`` along it,
``v`` across it, **v positive to the left**, heights ``z(u, v)`` [m] relative to the reference
line. The semantics below follow the official OpenCRG C API 1.2.0 (``crgLoader.c``,
``crgMgr.c``, ``crgEvalz.c``, ``crgEvalpk.c`` of asam-ev/OpenCRG); the tests compare this module
with figures the C API computed on the official sample files
(``tests/data/opencrg/capi_reference.json``; the samples themselves are not in the repository).

**File layout.** An ISO 8859-1 text header in sections, each opened by a line ``$KEYWORD`` and
closed by a line starting with ``$`` (``$!****`` lines are such closers). Header lines whose first
non-blank character is ``*`` are comments, ``!`` starts an inline comment. The data block starts
after the line ``$$$$`` (mandatory; lines between the last section and ``$$$$`` are comments or
blank).

* ``$CT`` — free comment text.
* ``$ROAD_CRG`` — ``KEY = value`` (the value is read like C ``atof``: its leading number).
  ``REFERENCE_LINE_INCREMENT`` (du [m]) is required; ``REFERENCE_LINE_START_U`` (u0, default 0),
  ``_END_U`` (checked against the row count; sets the binary record count),
  ``_START_X/_Y/_PHI`` (start point [m] and heading [rad], default 0), ``_END_X/_Y`` (end point:
  see the reference line), ``_START_Z`` / ``_END_Z`` (reference-line elevation [m]),
  ``_START_S`` (constant slope [m/m] when there is no slope channel), ``_START_B`` (constant
  banking [m/m] when there is no banking channel), ``LONG_SECTION_V_RIGHT`` / ``_LEFT`` /
  ``_INCREMENT`` (for numbered long sections; increment default 0.01 m; without ``_RIGHT`` the
  sections are centred on v = 0 as in the OpenCRG MATLAB reader — the C API puts the right-most
  section at v = 0 instead). Non-zero ``REFERENCE_LINE_OFFSET_*`` are refused (the C API ignores
  them; use the ``REFLINE_OFFSET_*`` modifiers). Other keys are kept in :attr:`CrgData.params`.
* ``$KD_Definition`` — ``#:`` format (below) and one ``D:`` line per data column, in column
  order: ``D:reference line phi,rad`` (heading), ``D:reference line slope,m/m``,
  ``D:reference line banking,m/m``, ``D:long section at v = X,m`` or ``D:long section N,m``
  (N = 1, 2, ... in order). ``U:`` (virtual) lines are ignored, other ``D:`` columns are read and
  dropped; ``reference line x/y/u`` columns are refused.
* ``$ROAD_CRG_OPTS`` (evaluation options; kept as text, not needed for the grid) and
  ``$ROAD_CRG_MODS`` (modifiers, applied: see below). ``$ROAD_CRG_FILE`` references are refused.

**Data formats** ``#:`` ``[L|K][R|D][F|B]I``: ``LRFI`` 10-character fields, 8 per 80-column line,
``LDFI`` 20-character fields, 4 per line, each cross section starting on a new line; a field
starting with ``*`` is missing (NaN), except ``**unused**`` which the C API reads as 0.
``KRBI`` / ``KDBI`` binary big-endian IEEE real32 / real64, one record of ``n_channels`` values per
cross section, records back to back (``L..BI``: each record padded to a multiple of 80 bytes);
NaN is missing. The binary block starts after the ``$$$$`` line's line end; its record count is
``round((END_U - START_U) / du) + 1`` when ``END_U`` is given (trailing padding is ignored).
Compact ASCII (``KRFI``/``KDFI``) is refused.

**Reference line** (per cross section ``i = 0 .. n-1``, :math:`u_i = u_0 + i\,\Delta u`). The
phi column holds the heading :math:`\varphi_i` of the segment from row ``i-1`` to ``i``;
:math:`\varphi_0` = ``REFERENCE_LINE_START_PHI`` (the first row's field is a placeholder). The
points are Euler sums :math:`x_{i+1} = x_i + \Delta u \cos\varphi_{i+1}`,
:math:`y_{i+1} = y_i + \Delta u \sin\varphi_{i+1}` from ``START_X/Y``; when ``END_X`` and
``END_Y`` are given the C API blends a backward sum from the end point :math:`\tilde x_i` in:
:math:`x_{i+1} = (1-f_i)(x_i + \Delta u\cos\varphi_{i+1}) + f_i \tilde x_{i+1}`,
:math:`f_i = (i+1)/(n-1)`. Without a phi column the line is straight with heading
:math:`\varphi_0`. The **curvature** of row ``i`` is OpenCRG's three-point value over
:math:`n_U = \max(1, \lfloor 0.5\,\mathrm{m}/\Delta u \rfloor)` rows,

.. math:: \kappa_i = \frac{(P_i - P_{i-n_U}) \times (P_{i+n_U} - P_i)}{(n_U \Delta u)^3}
          \quad [1/\mathrm{m}],\ \text{left turn positive},

and 0 where the stencil leaves the grid (:math:`i < n_U` or :math:`i + n_U \ge n`) or without a
phi column; the C API returns it for every ``u`` in :math:`[u_i, u_{i+1})`.
Reference-line elevation: :math:`z_{ref,0}` = ``START_Z``,
:math:`z_{ref,i+1} = z_{ref,i} + s_{i+1}\,\Delta u` (slope column, or the constant ``START_S``;
with ``END_Z`` blended like x with :math:`f_i = i/(n-1)`, the last value being the backward sum);
constant ``START_Z`` when there is neither.

**Surface**: :math:`z(u_i, v_j) = z_{ij} + z_{ref,i} + b_i v_j`, banking :math:`b_i` (column or
``START_B``), bilinear between nodes.

**Modifiers** (``$ROAD_CRG_MODS``; names case-insensitive). Without the block OpenCRG applies
the defaults ``GRID_NAN_MODE = 2`` and ``REFPOINT_X = REFPOINT_Y = REFPOINT_Z = REFPOINT_PHI = 0``
(reference point u0 and the right-most v: the road is moved so that this point lies at
x = y = z = 0 with heading 0). A block replaces the defaults: only what it lists applies. All C-API
modifiers are implemented: ``SCALE_Z_GRID``, ``SCALE_SLOPE``, ``SCALE_BANKING``, ``SCALE_LENGTH``
(du), ``SCALE_WIDTH`` (v), ``SCALE_CURVATURE`` (:math:`\varphi_i \to \varphi_0 + c(\varphi_i -
\varphi_0)`), ``GRID_NAN_MODE`` (0 keep NaN, 1 replace by ``GRID_NAN_OFFSET``, 2 keep the last
value: a missing value takes the nearest valid value to its right (lower v), missing values at
the right edge the nearest to their left, plus ``GRID_NAN_OFFSET``), ``REFPOINT_U[_FRACTION]``,
``REFPOINT_U_OFFSET``, ``REFPOINT_V[_FRACTION]``, ``REFPOINT_V_OFFSET``, ``REFPOINT_X/Y/Z/PHI``
(move the surface point at the reference point to the given place and heading) and, when no
``REFPOINT_*`` is given, ``REFLINE_OFFSET_X/Y/Z/PHI`` with ``REFLINE_ROTCENTER_X/Y`` (rotate by
the phi offset about the centre, default the start point, then shift). Unknown keys, out-of-range
values and contradictory pairs are refused, naming the key. Known differences from the C API (not
in its samples): it adds ``GRID_NAN_OFFSET`` to the first filled run of a cross section only (a
flag it does not reset), this module to every run; with unequally spaced v positions and no
``LONG_SECTION_V_RIGHT`` its default reference point is at v = 0, here at the right-most section.

**Conversion to the road grid** (:func:`crg_to_road`): track coordinate ``s = u``, lateral
``y = -v`` (vehicle y is rightwards), columns reversed so that y ascends; heights the surface
above (modifiers applied); non-uniform v is resampled linearly onto a uniform grid of the smallest
v spacing; :attr:`RoadGrid.curvature` is :math:`\kappa_i`. :func:`road_to_crg` is the inverse
(straight reference line unless the grid has curvature; an empty modifier block so that OpenCRG
readers take the heights as they are; a closed loop's period is not stored).

**Precision.** The writer prints each value with the most digits its field holds: LRFI fixed-point
``%10.{8-k}f`` for a value with ``k`` integer digits (7 decimals = 0.1 µm for |z| < 10 m), LDFI
``%20.13e`` (14 significant digits, below the 15 that decimal → double → decimal preserves).
Reading a written file therefore returns exactly ``float(text)`` of each printed value, and
writing what was read reproduces the file byte for byte.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.vehicle.road import RoadGrid

CrgFormat = Literal["LRFI", "LDFI"]
"""The ASCII formats this module writes."""
CrgFileFormat = Literal["LRFI", "LDFI", "KRBI", "KDBI", "LRBI", "LDBI"]
"""The formats it reads."""
_WIDTH: dict[str, int] = {"LRFI": 10, "LDFI": 20}
_PER_RECORD: dict[str, int] = {"LRFI": 8, "LDFI": 4}
_BINARY: dict[str, tuple[str, bool]] = {"KRBI": (">f4", False), "KDBI": (">f8", False),
                                        "LRBI": (">f4", True), "LDBI": (">f8", True)}
_FORMATS = frozenset(_WIDTH) | frozenset(_BINARY)
_SECTIONS = ("CT", "ROAD_CRG", "KD_DEFINITION", "ROAD_CRG_OPTS", "ROAD_CRG_MODS", "ROAD_CRG_MPRO")
_CURV_STENCIL_M = 0.5
"""Half length [m] of OpenCRG's three-point curvature stencil (``n_U = floor(0.5 / du)``)."""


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
            such block (then OpenCRG's default modifiers apply, see the module docstring).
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
    """Value of one ASCII data field: ``*...`` is missing (NaN), ``**unused**`` is 0 (as in the
    C API), a Fortran ``D`` exponent is an ``E``; anything else non-numeric is an error."""
    t = text.strip()
    if not t:
        raise ValueError("empty field")
    if t.startswith("*"):
        return 0.0 if t == "**unused**" else math.nan
    return float(t.replace("D", "E").replace("d", "e"))


_LEADING_NUMBER = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][-+]?\d+)?)")


def _leading_number(text: str) -> float | None:
    """The number a header value starts with (C ``atof`` semantics: ``2.0+e00`` is 2.0)."""
    m = _LEADING_NUMBER.match(text)
    if not m:
        return None
    return float(m.group(1).replace("D", "E").replace("d", "e"))


# --------------------------------------------------------------------------------------------
# reader
# --------------------------------------------------------------------------------------------
_V_AT = re.compile(r"^long section at v\s*=\s*([-+0-9.eE]+)$", re.IGNORECASE)
_V_NUM = re.compile(r"^long section\s+(\d+)$", re.IGNORECASE)


def _strip_inline(line: str) -> str:
    return line.split("!", 1)[0].rstrip()


def _lines(raw: bytes) -> Iterator[tuple[int, str, int]]:
    """(1-based line number, text without line end, byte offset after the line end)."""
    pos, ln, n = 0, 0, len(raw)
    while pos < n:
        nl = raw.find(b"\n", pos)
        end = n if nl < 0 else nl + 1
        ln += 1
        yield ln, raw[pos:end].decode("latin-1").rstrip("\r\n"), end
        pos = end


@dataclass
class _Header:
    """Parser state of the text header."""

    p: Path
    section: str | None = None
    seen: set[str] = field(default_factory=set)
    comment: list[str] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=dict)
    opts: dict[str, str] = field(default_factory=dict)
    mods: dict[str, str] | None = None
    fmt: str = "KRBI"  # OpenCRG default when no #: line is given
    channels: list[tuple[str, float | int | None]] = field(default_factory=list)

    def feed(self, ln: int, raw: str) -> None:
        p = self.p
        if self.section == "CT" and not raw.startswith("$"):
            self.comment.append(raw)
            return
        if raw.startswith("$"):
            key = _strip_inline(raw[1:]).strip().upper()
            if not key:
                self.section = None
            elif key in _SECTIONS:
                self.section = key
                self.seen.add(key)
                if key == "ROAD_CRG_MODS":
                    self.mods = {}  # a block replaces the default modifiers
            elif key == "ROAD_CRG_FILE":
                raise CrgError(f"{p}:{ln}: $ROAD_CRG_FILE references to other files are not "
                               "supported; read the referenced file itself")
            else:
                raise CrgError(f"{p}:{ln}: unknown CRG section ${key}")
            return
        stripped = raw.strip()
        if not stripped or stripped.startswith("*"):
            return
        text = _strip_inline(raw).strip()
        if not text:
            return
        sec = self.section
        if sec in ("ROAD_CRG", "ROAD_CRG_OPTS", "ROAD_CRG_MODS"):
            if "=" not in text:
                raise CrgError(f"{p}:{ln}: expected KEY = value in ${sec}, got {text!r}")
            k, val = (s.strip() for s in text.split("=", 1))
            k = k.upper()
            if sec == "ROAD_CRG_OPTS":
                self.opts[k] = val
            elif sec == "ROAD_CRG_MODS":
                assert self.mods is not None
                self.mods[k] = val
            else:
                num = _leading_number(val)
                if num is None:
                    if k.startswith(("REFERENCE_LINE_", "LONG_SECTION_")):
                        raise CrgError(f"{p}:{ln}: {k} = {val!r} is not a number")
                    return
                if k.startswith("REFERENCE_LINE_OFFSET_") and num != 0.0:
                    raise CrgError(f"{p}:{ln}: {k} = {val} is not applied by OpenCRG readers; "
                                   f"use $ROAD_CRG_MODS REFLINE_{k[15:]} instead")
                self.params[k] = num
        elif sec == "ROAD_CRG_MPRO":
            return
        elif sec == "KD_DEFINITION":
            if text.startswith("#:"):
                self.fmt = text[2:].strip()[:4].upper()
            elif text.upper().startswith("U:"):
                return
            elif text.upper().startswith("D:"):
                self.channels.append(_channel(text[2:], p, ln))
            else:
                raise CrgError(f"{p}:{ln}: unexpected line in $KD_Definition: {text!r}")
        else:
            raise CrgError(f"{p}:{ln}: text outside any section (data start only after the "
                           f"$$$$ line): {text[:40]!r}")


def read_crg(path: str | Path) -> CrgData:
    """Read an OpenCRG file (LRFI/LDFI text, KRBI/KDBI/LRBI/LDBI binary).

    Raises :class:`CrgError` naming the file, the line (header and ASCII data) or record
    (binary data) and what is wrong.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise CrgError(f"{p}: cannot read CRG file ({exc.strerror or exc})") from None
    hdr = _Header(p)
    data_off: int | None = None
    data_ln = 0
    for ln, line, end in _lines(raw):
        if line.startswith("$$$$"):
            if hdr.section == "CT":  # as in the C API, any $ line only closes the comment
                hdr.section = None
                continue
            data_off, data_ln = end, ln + 1
            break
        hdr.feed(ln, line)
    if data_off is None:
        raise CrgError(f"{p}: no $$$$ line (OpenCRG data start after a line of $$$$)")
    if "KD_DEFINITION" not in hdr.seen or not hdr.channels:
        raise CrgError(f"{p}: no $KD_Definition channel definitions (D: lines)")
    fmt = hdr.fmt
    if fmt not in _FORMATS:
        raise CrgError(f"{p}: data format #:{fmt} not supported (LRFI, LDFI, KRBI, KDBI, LRBI, "
                       "LDBI)")
    params = hdr.params
    if "REFERENCE_LINE_INCREMENT" not in params:
        raise CrgError(f"{p}: $ROAD_CRG lacks the mandatory REFERENCE_LINE_INCREMENT")
    du = params["REFERENCE_LINE_INCREMENT"]
    if not du > 0:
        raise CrgError(f"{p}: REFERENCE_LINE_INCREMENT must be > 0, got {du}")
    nch = len(hdr.channels)
    if fmt in _BINARY:
        rows = _read_binary(raw[data_off:], nch, fmt, params, p)
    else:
        text = raw[data_off:].decode("latin-1").splitlines()
        rows = _read_rows(text, nch, fmt, p, data_ln)
    return _assemble(rows, hdr, fmt, p)


def _channel(label: str, p: Path, ln: int) -> tuple[str, float | int | None]:
    name = _strip_inline(label).split(",", 1)[0].strip()
    low = re.sub(r"\s+", " ", name.lower())
    if low == "reference line phi":
        return ("phi", None)
    if low == "reference line slope":
        return ("slope", None)
    if low == "reference line banking":
        return ("banking", None)
    if low in ("reference line x", "reference line y", "reference line u"):
        raise CrgError(f"{p}:{ln}: data channel {name!r} is not supported (the reference line "
                       "must be given by u increment and phi)")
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
    """ASCII data: each cross section on ceil(nch / per) lines of fixed-width fields (values
    separated by blanks are accepted too); blank lines are skipped."""
    w, per = _WIDTH[fmt], _PER_RECORD[fmt]
    rows: list[list[float]] = []
    cur: list[float] = []
    last = 0
    for off, line in enumerate(lines):
        if not line.strip():
            continue
        last = off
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
                    raise ValueError(f"expected {m} values") from None
                vals = [_parse_field(t) for t in toks]
            except ValueError as exc:
                raise CrgError(f"{p}:{first_ln + off}: bad {fmt} data record ({exc}): "
                               f"{line[:40]!r}") from None
        cur.extend(vals)
        if len(cur) == nch:
            rows.append(cur)
            cur = []
    if cur:
        raise CrgError(f"{p}:{first_ln + last}: truncated data: the last cross section (row "
                       f"{len(rows)}) has {len(cur)} of {nch} values")
    if len(rows) < 2:
        raise CrgError(f"{p}: need at least 2 data rows, found {len(rows)}")
    return np.array(rows)


def _read_binary(body: bytes, nch: int, fmt: str, params: dict[str, float],
                 p: Path) -> np.ndarray:
    """Binary data: big-endian real32/real64 records of ``nch`` values (L..BI: padded to a
    multiple of 80 bytes); the record count comes from REFERENCE_LINE_END_U when given."""
    dtype, padded = _BINARY[fmt]
    w = int(dtype[-1])
    rec = nch * w
    if padded:
        rec = -(-rec // 80) * 80
    if "REFERENCE_LINE_END_U" in params:
        u0 = params.get("REFERENCE_LINE_START_U", 0.0)
        span = (params["REFERENCE_LINE_END_U"] - u0) / params["REFERENCE_LINE_INCREMENT"]
        if span < 1.0 - 1e-9:
            raise CrgError(f"{p}: REFERENCE_LINE_END_U = {params['REFERENCE_LINE_END_U']} "
                           f"leaves fewer than 2 cross sections from START_U = {u0}")
        n = int(span + 0.5) + 1
        if n * rec > len(body):
            raise CrgError(f"{p}: truncated {fmt} data: REFERENCE_LINE_END_U implies {n} records "
                           f"of {rec} bytes, the data block holds {len(body)} bytes "
                           f"(record {len(body) // rec + 1} is incomplete)")
    else:
        n = len(body) // rec
        if len(body) - n * rec >= 80:
            raise CrgError(f"{p}: {fmt} data block of {len(body)} bytes is not a whole number "
                           f"of {rec}-byte records (record {n + 1} is incomplete)")
    if n < 2:
        raise CrgError(f"{p}: need at least 2 data records, found {n}")
    flat = np.frombuffer(body, dtype=dtype, count=n * rec // w)
    return flat.reshape(n, rec // w)[:, :nch].astype(np.float64)


def _assemble(rows: np.ndarray, hdr: _Header, fmt: str, p: Path) -> CrgData:
    channels, params = hdr.channels, hdr.params
    kinds = [c[0] for c in channels]
    if "v_at" in kinds and "v_num" in kinds:
        raise CrgError(f"{p}: long sections given both by position and by number")
    cols = [i for i, k in enumerate(kinds) if k in ("v_at", "v_num")]
    if len(cols) < 2:
        raise CrgError(f"{p}: need at least 2 long-section channels (D:long section ...), "
                       f"found {len(cols)}")
    nv = len(cols)
    if "v_at" in kinds:
        v = np.array([float(channels[i][1]) for i in cols])  # type: ignore[arg-type]
    else:
        idx = np.array([int(channels[i][1]) for i in cols])  # type: ignore[arg-type]
        if sorted(idx.tolist()) != list(range(1, nv + 1)):
            raise CrgError(f"{p}: numbered long sections must be 1 .. {nv}, got "
                           f"{sorted(idx.tolist())[:5]}...")
        inc = params.get("LONG_SECTION_V_INCREMENT", 0.01)
        if not inc > 0:
            raise CrgError(f"{p}: LONG_SECTION_V_INCREMENT must be > 0, got {inc}")
        if "LONG_SECTION_V_RIGHT" in params:
            right = params["LONG_SECTION_V_RIGHT"]
            if "LONG_SECTION_V_LEFT" in params:
                left = params["LONG_SECTION_V_LEFT"]
                if abs(right + (nv - 1) * inc - left) > 1e-3 * inc:
                    raise CrgError(
                        f"{p}: LONG_SECTION_V_LEFT = {left} does not match V_RIGHT = {right} + "
                        f"({nv} - 1) x V_INCREMENT = {inc}"
                        + ("" if "LONG_SECTION_V_INCREMENT" in params else " (the default)"))
        elif "LONG_SECTION_V_LEFT" in params:
            right = params["LONG_SECTION_V_LEFT"] - (nv - 1) * inc
        else:
            right = -0.5 * (nv - 1) * inc
        v = right + (idx - 1) * inc
    order = np.argsort(v, kind="stable")
    z = rows[:, cols][:, order]
    v = v[order]
    if np.any(np.diff(v) < 1e-6):
        raise CrgError(f"{p}: long-section positions closer than 1e-6 m (or repeated)")
    du = params["REFERENCE_LINE_INCREMENT"]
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
        phi[0] = params.get("REFERENCE_LINE_START_PHI", 0.0)
        bad = np.flatnonzero(~np.isfinite(phi))
        if bad.size:
            raise CrgError(f"{p}: reference line phi is missing in cross section {bad[0]} "
                           f"(u = {u[bad[0]]})")
    slope = channel("slope")
    if slope is not None:
        slope[0] = 0.0 if not math.isfinite(slope[0]) else slope[0]
        bad = np.flatnonzero(~np.isfinite(slope))
        if bad.size:
            raise CrgError(f"{p}: reference line slope is missing in cross section {bad[0]} "
                           f"(u = {u[bad[0]]})")
    banking = channel("banking")
    if banking is not None:
        bad = np.flatnonzero(~np.isfinite(banking))
        if bad.size:
            raise CrgError(f"{p}: reference line banking is missing in cross section {bad[0]} "
                           f"(u = {u[bad[0]]})")
    try:
        return CrgData(u=u, v=v, z=z, phi=phi, slope=slope, banking=banking,
                       comment="\n".join(hdr.comment), params=params, options=hdr.opts,
                       modifiers=hdr.mods, fmt=fmt, source=str(p))  # type: ignore[arg-type]
    except CrgError as exc:
        raise CrgError(f"{p}: {exc}") from None


# --------------------------------------------------------------------------------------------
# modifiers, reference line, surface (OpenCRG semantics, see the module docstring)
# --------------------------------------------------------------------------------------------
_MOD_KEYS = frozenset({
    "SCALE_Z_GRID", "SCALE_SLOPE", "SCALE_BANKING", "SCALE_LENGTH", "SCALE_WIDTH",
    "SCALE_CURVATURE", "GRID_NAN_MODE", "GRID_NAN_OFFSET", "REFLINE_ROTCENTER_X",
    "REFLINE_ROTCENTER_Y", "REFLINE_OFFSET_PHI", "REFLINE_OFFSET_X", "REFLINE_OFFSET_Y",
    "REFLINE_OFFSET_Z", "REFPOINT_U_FRACTION", "REFPOINT_U_OFFSET", "REFPOINT_U",
    "REFPOINT_V_FRACTION", "REFPOINT_V_OFFSET", "REFPOINT_V", "REFPOINT_X", "REFPOINT_Y",
    "REFPOINT_Z", "REFPOINT_PHI"})
_REFPOINT_KEYS = ("REFPOINT_U_FRACTION", "REFPOINT_U", "REFPOINT_V_FRACTION", "REFPOINT_V",
                  "REFPOINT_X", "REFPOINT_Y", "REFPOINT_Z", "REFPOINT_PHI")
_OFFSET_KEYS = ("REFLINE_OFFSET_PHI", "REFLINE_OFFSET_X", "REFLINE_OFFSET_Y", "REFLINE_OFFSET_Z")
DEFAULT_MODIFIERS: dict[str, float] = {"GRID_NAN_MODE": 2.0, "REFPOINT_X": 0.0,
                                       "REFPOINT_Y": 0.0, "REFPOINT_Z": 0.0,
                                       "REFPOINT_PHI": 0.0}
"""What OpenCRG applies when a file has no ``$ROAD_CRG_MODS`` block."""


def crg_modifiers(data: CrgData) -> dict[str, float]:
    """The modifiers that apply to ``data`` (upper-case key -> value), checked.

    :data:`DEFAULT_MODIFIERS` when the file has no ``$ROAD_CRG_MODS`` block, else exactly the
    block's entries. Raises :class:`CrgError` naming the key for an unknown modifier, a value
    that is not a number, ``GRID_NAN_MODE`` outside 0/1/2, ``SCALE_LENGTH``/``SCALE_WIDTH``
    <= 0, ``GRID_NAN_OFFSET`` with ``GRID_NAN_MODE = 0``, both ``REFPOINT_U`` and
    ``REFPOINT_U_FRACTION`` (or v), or ``REFPOINT_*`` together with ``REFLINE_OFFSET_*``.
    """
    where = data.where
    if data.modifiers is None:
        return dict(DEFAULT_MODIFIERS)
    out: dict[str, float] = {}
    for key, text in data.modifiers.items():
        k = key.upper()
        if k not in _MOD_KEYS:
            raise CrgError(f"{where}: $ROAD_CRG_MODS {key} is not an OpenCRG modifier (known: "
                           "SCALE_*, GRID_NAN_*, REFLINE_*, REFPOINT_*)")
        val = _leading_number(text)
        if val is None or not math.isfinite(val):
            raise CrgError(f"{where}: $ROAD_CRG_MODS {key} = {text!r} is not a number")
        out[k] = val
    if "GRID_NAN_MODE" in out and out["GRID_NAN_MODE"] not in (0.0, 1.0, 2.0):
        raise CrgError(f"{where}: $ROAD_CRG_MODS GRID_NAN_MODE = {out['GRID_NAN_MODE']:g} "
                       "must be 0 (keep NaN), 1 (set to offset) or 2 (keep last value)")
    for k in ("SCALE_LENGTH", "SCALE_WIDTH"):
        if k in out and not out[k] > 0:
            raise CrgError(f"{where}: $ROAD_CRG_MODS {k} = {out[k]:g} must be > 0")
    if "GRID_NAN_OFFSET" in out:
        mode = out.setdefault("GRID_NAN_MODE", 2.0)
        if mode == 0.0:
            raise CrgError(f"{where}: $ROAD_CRG_MODS GRID_NAN_OFFSET with GRID_NAN_MODE = 0 "
                           "(NaNs kept) is contradictory")
    for a, b in (("REFPOINT_U", "REFPOINT_U_FRACTION"), ("REFPOINT_V", "REFPOINT_V_FRACTION")):
        if a in out and b in out:
            raise CrgError(f"{where}: $ROAD_CRG_MODS gives both {a} and {b}; use one")
    byref = [k for k in _REFPOINT_KEYS if k in out]
    byoff = [k for k in _OFFSET_KEYS if k in out]
    if byref and byoff:
        raise CrgError(f"{where}: $ROAD_CRG_MODS {byref[0]} (position by reference point) and "
                       f"{byoff[0]} (position by offset) exclude each other")
    return out


def fill_missing(z: np.ndarray, mode: int = 2, offset: float = 0.0) -> np.ndarray:
    """Missing heights (NaN) of a (n_u, n_v) grid filled per cross section, OpenCRG's
    ``GRID_NAN_MODE``: 0 keep, 1 set to ``offset``, 2 (default) keep the last value — the
    nearest valid value at lower v (to the right), or at the right edge the nearest valid value
    at higher v — plus ``offset``. A cross section without any valid value stays NaN."""
    out = np.array(z, dtype=float)
    if mode == 0:
        return out
    nan = np.isnan(out)
    if not nan.any():
        return out
    if mode == 1:
        out[nan] = offset
        return out
    nv = out.shape[1]
    idx = np.where(~nan, np.arange(nv)[None, :], -1)
    last = np.maximum.accumulate(idx, axis=1)  # nearest valid column at or below j
    idx_hi = np.where(~nan, np.arange(nv)[None, :], nv)
    first = np.minimum.accumulate(idx_hi[:, ::-1], axis=1)[:, ::-1]  # nearest valid at or above
    src = np.where(last >= 0, last, first)
    rows = np.arange(out.shape[0])[:, None]
    ok = src < nv
    filled = np.where(ok, out[rows, np.clip(src, 0, nv - 1)], np.nan)
    out[nan] = filled[nan] + offset
    return out


@dataclass(frozen=True)
class CrgSurface:
    """An OpenCRG road as the official reader evaluates it: modifiers applied, per cross section.

    Attributes:
        u: (n_u,) reference-line coordinate [m] (``SCALE_LENGTH`` applied).
        v: (n_v,) long-section positions [m], positive left (``SCALE_WIDTH`` applied).
        z: (n_u, n_v) surface elevation at the nodes [m]:
            :math:`z_{ij} + z_{ref,i} + b_i v_j` plus the positioning shift; NaN only where
            ``GRID_NAN_MODE = 0`` (or a modifier block without it) kept missing values.
        x, y: (n_u,) reference-line points [m] (positioning applied).
        phi: (n_u,) heading [rad], phi[i] that of the segment from row i-1 to i.
        curvature: (n_u,) reference-line curvature :math:`\\kappa_i` [1/m], left positive.
        z_ref: (n_u,) reference-line elevation [m] (before the positioning shift).
        banking: (n_u,) cross slope [m/m].
        modifiers: the modifiers that were applied.
    """

    u: np.ndarray
    v: np.ndarray
    z: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    curvature: np.ndarray
    z_ref: np.ndarray
    banking: np.ndarray
    modifiers: dict[str, float]

    @property
    def du(self) -> float:
        """Cross-section spacing [m]."""
        return float(self.u[1] - self.u[0])

    def height(self, u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
        """Bilinear surface height z(u, v) [m], clamped to the grid beyond its borders (the
        OpenCRG default border mode, keep last)."""
        ub, vb = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        nu = self.u.shape[0]
        fu = np.clip((ub - self.u[0]) / self.du, 0.0, nu - 1.0)
        i = np.minimum(fu.astype(int), nu - 2)
        tu = fu - i
        vc = np.clip(vb, self.v[0], self.v[-1])
        j = np.clip(np.searchsorted(self.v, vc, side="right") - 1, 0, self.v.shape[0] - 2)
        tv = (vc - self.v[j]) / (self.v[j + 1] - self.v[j])
        z = self.z
        return ((1 - tu) * ((1 - tv) * z[i, j] + tv * z[i, j + 1])
                + tu * ((1 - tv) * z[i + 1, j] + tv * z[i + 1, j + 1]))

    def heading_at(self, u: float) -> float:
        """Heading [rad] the C API reports at ``u``: phi[i] of the row interval
        :math:`[u_i, u_{i+1})`, the first row's heading where the curvature stencil does not fit
        at the start and the last row's at the end (there the C API uses the header's
        ``REFERENCE_LINE_END_PHI``, or 0 when it is absent; without a phi column it reports that
        value everywhere, this method the start heading)."""
        nu = self.u.shape[0]
        n_u = _stencil(self.du)
        f = (u - self.u[0]) / self.du
        i = 0 if f < 0 else min(int(f), nu - 2)
        if i < n_u:
            return float(self.phi[0])
        if i + n_u >= nu:
            return float(self.phi[-1])
        return float(self.phi[i])

    def xy_at(self, u: float, v: float) -> tuple[float, float]:
        """Plane position [m] of the surface point (u, v), as the C API maps it: linear along
        each reference-line segment, offset by v along the mitred normals at its ends; straight
        continuation beyond the ends."""
        x, y, du, nu = self.x, self.y, self.du, self.u.shape[0]
        f = (u - self.u[0]) / du
        i = 0 if f < 0 else min(int(f), nu - 2)
        t = f - i
        if t < 0 or t > 1:
            h = self.phi[0] if t < 0 else self.phi[-1]
            k = 0 if t < 0 else nu - 1
            d = (t if t < 0 else t - 1) * du
            return (float(x[k] + d * math.cos(h) - v * math.sin(h)),
                    float(y[k] + d * math.sin(h) + v * math.cos(h)))

        def unit_normal(a: int, b: int) -> np.ndarray:
            n = np.array([-(y[b] - y[a]), x[b] - x[a]])
            ln = math.hypot(n[0], n[1])
            return n / ln if ln >= 1e-10 else n

        n12 = unit_normal(i, i + 1)
        n1 = unit_normal(i - 1, i + 1) if i > 0 else n12
        n2 = unit_normal(i, i + 2) if i < nu - 2 else n12
        d1, d2 = float(n1 @ n12), float(n2 @ n12)
        n1 = n1 / d1 if abs(d1) > 1e-10 else n1
        n2 = n2 / d2 if abs(d2) > 1e-10 else n2
        a = np.array([x[i], y[i]]) + v * n1
        b = np.array([x[i + 1], y[i + 1]]) + v * n2
        pt = a + t * (b - a)
        return float(pt[0]), float(pt[1])


def _stencil(du: float) -> int:
    return max(1, int(_CURV_STENCIL_M / du))


def _blend(start: float, end: float, steps: np.ndarray, first: int) -> np.ndarray:
    """C-API forward/backward integration of ``steps`` (steps[i] = increment from i-1 to i):
    the backward sum from ``end`` blended into the forward sum, weight ``(i + first)/(n - 1)``
    on the backward value (x/y: first = 1 over all rows; z: first = 0, last row backward)."""
    n = steps.shape[0]
    back = np.empty(n)
    back[-1] = end
    back[:-1] = end - np.cumsum(steps[:0:-1])[::-1]
    out = np.empty(n)
    out[0] = start
    s, b = steps.tolist(), back.tolist()
    cur = start
    last = n - 1 if first == 1 else n - 2
    for i in range(last):
        f = (i + first) / (n - 1)
        cur = (1.0 - f) * (cur + s[i + 1]) + f * b[i + 1]
        out[i + 1] = cur
    if first == 0:
        out[-1] = back[-1]
    return out


def crg_surface(data: CrgData) -> CrgSurface:
    """The road surface and reference line of ``data`` with its modifiers applied (module
    docstring: reference line, curvature, surface, modifiers), as the C API evaluates it after
    ``crgLoaderReadFile`` + ``crgCheck`` + ``crgDataSetModifiersApply``."""
    mods = crg_modifiers(data)
    prm = data.params
    nu = data.u.shape[0]
    u0, du = float(data.u[0]), data.du
    v = np.asarray(data.v, float).copy()
    z = np.array(data.z, dtype=float)
    phi = None if data.phi is None else np.asarray(data.phi, float).copy()
    slope = None if data.slope is None else np.asarray(data.slope, float).copy()
    bank = None if data.banking is None else np.asarray(data.banking, float).copy()
    s_const = prm.get("REFERENCE_LINE_START_S", 0.0)
    b_const = prm.get("REFERENCE_LINE_START_B", 0.0)
    use_end_xy = "REFERENCE_LINE_END_X" in prm and "REFERENCE_LINE_END_Y" in prm
    use_end_z = "REFERENCE_LINE_END_Z" in prm
    if "SCALE_Z_GRID" in mods:
        z *= mods["SCALE_Z_GRID"]
    if "SCALE_SLOPE" in mods:
        s_const *= mods["SCALE_SLOPE"]
        if slope is not None:
            slope *= mods["SCALE_SLOPE"]
        use_end_z = False
    if "SCALE_BANKING" in mods:
        b_const *= mods["SCALE_BANKING"]
        if bank is not None:
            bank *= mods["SCALE_BANKING"]
    if "SCALE_LENGTH" in mods:
        du *= mods["SCALE_LENGTH"]
        use_end_xy = use_end_z = False
    if "SCALE_WIDTH" in mods:
        v *= mods["SCALE_WIDTH"]
    if "SCALE_CURVATURE" in mods and phi is not None:
        phi[1:] = phi[0] + mods["SCALE_CURVATURE"] * (phi[1:] - phi[0])
        use_end_xy = False
    if "GRID_NAN_MODE" in mods:
        z = fill_missing(z, int(mods["GRID_NAN_MODE"]), mods.get("GRID_NAN_OFFSET", 0.0))
    u = u0 + du * np.arange(nu)

    # reference line x, y, heading
    x0, y0 = prm.get("REFERENCE_LINE_START_X", 0.0), prm.get("REFERENCE_LINE_START_Y", 0.0)
    phi0 = prm.get("REFERENCE_LINE_START_PHI", 0.0)
    if phi is None:
        heading = np.full(nu, phi0)
        x = x0 + du * np.arange(nu) * math.cos(phi0)
        y = y0 + du * np.arange(nu) * math.sin(phi0)
    else:
        heading = phi
        cx, sy = du * np.cos(phi), du * np.sin(phi)
        if use_end_xy:
            x = _blend(x0, prm["REFERENCE_LINE_END_X"], cx, 1)
            y = _blend(y0, prm["REFERENCE_LINE_END_Y"], sy, 1)
        else:
            x = x0 + np.concatenate([[0.0], np.cumsum(cx[1:])])
            y = y0 + np.concatenate([[0.0], np.cumsum(sy[1:])])
    curv = np.zeros(nu)
    n_u = _stencil(du)
    if phi is not None and nu > 2 * n_u:
        i = np.arange(n_u, nu - n_u)
        dx0, dx1 = x[i] - x[i - n_u], x[i + n_u] - x[i]
        dy0, dy1 = y[i] - y[i - n_u], y[i + n_u] - y[i]
        curv[i] = (dx0 * dy1 - dy0 * dx1) * (1.0 / (du * n_u) ** 3)

    # reference line elevation and banking
    z0 = prm.get("REFERENCE_LINE_START_Z", 0.0)
    if slope is None and s_const == 0.0:
        z_ref = np.full(nu, z0)
    else:
        steps = du * (slope if slope is not None else np.full(nu, s_const))
        if use_end_z:
            z_ref = _blend(z0, prm["REFERENCE_LINE_END_Z"], steps, 0)
        else:
            z_ref = z0 + np.concatenate([[0.0], np.cumsum(steps[1:])])
    b = bank if bank is not None else np.full(nu, b_const)
    zs = z + z_ref[:, None] + b[:, None] * v[None, :]
    surf = CrgSurface(u=u, v=v, z=zs, x=x, y=y, phi=heading, curvature=curv, z_ref=z_ref,
                      banking=b, modifiers=mods)
    return _position(surf, mods, data.where)


def _position(s: CrgSurface, mods: dict[str, float], where: str) -> CrgSurface:
    """Apply the positioning modifiers (reference point or reference-line offset)."""
    if any(k in mods for k in _REFPOINT_KEYS):
        if "REFPOINT_U" in mods:
            up = mods["REFPOINT_U"]
        else:
            up = (s.u[0] + mods.get("REFPOINT_U_FRACTION", 0.0) * (s.u[-1] - s.u[0])
                  + mods.get("REFPOINT_U_OFFSET", 0.0))
        if "REFPOINT_V" in mods:
            vp = mods["REFPOINT_V"]
        else:
            vp = (s.v[0] + mods.get("REFPOINT_V_FRACTION", 0.0) * (s.v[-1] - s.v[0])
                  + mods.get("REFPOINT_V_OFFSET", 0.0))
        xf, yf = s.xy_at(float(up), float(vp))
        zf = float(s.height(up, vp))
        if not math.isfinite(zf):
            raise CrgError(f"{where}: the reference point (u = {up}, v = {vp}) has no height "
                           "(missing values kept); cannot apply REFPOINT_Z")
        rot = mods.get("REFPOINT_PHI", 0.0) - s.heading_at(float(up))
        cx, cy = xf, yf
        tx, ty = mods.get("REFPOINT_X", 0.0) - xf, mods.get("REFPOINT_Y", 0.0) - yf
        tz = mods.get("REFPOINT_Z", 0.0) - zf
    elif any(k in mods for k in _OFFSET_KEYS):
        cx = mods.get("REFLINE_ROTCENTER_X", float(s.x[0]))
        cy = mods.get("REFLINE_ROTCENTER_Y", float(s.y[0]))
        rot = mods.get("REFLINE_OFFSET_PHI", 0.0)
        tx, ty = mods.get("REFLINE_OFFSET_X", 0.0), mods.get("REFLINE_OFFSET_Y", 0.0)
        tz = mods.get("REFLINE_OFFSET_Z", 0.0)
    else:
        return s
    c, sn = math.cos(rot), math.sin(rot)
    dx, dy = s.x - cx, s.y - cy
    x = cx + c * dx - sn * dy + tx
    y = cy + sn * dx + c * dy + ty
    return CrgSurface(u=s.u, v=s.v, z=s.z + tz, x=x, y=y, phi=s.phi + rot,
                      curvature=s.curvature, z_ref=s.z_ref, banking=s.banking,
                      modifiers=s.modifiers)


# --------------------------------------------------------------------------------------------
# writer
# --------------------------------------------------------------------------------------------
def write_crg(path: str | Path, data: CrgData, fmt: CrgFormat | None = None) -> Path:
    """Write ``data`` as an ASCII OpenCRG file; returns the path.

    ``fmt`` default: ``data.fmt`` for ASCII data, LDFI (lossless) for data read from a binary
    file. Long sections are written by position (``D:long section at v = X,m``); phi/slope/
    banking channels only when present; a ``$ROAD_CRG_MODS`` block when ``data.modifiers`` is
    not ``None`` (an empty one switches OpenCRG's default modifiers off). Header values use
    Python's shortest round-trip repr.
    """
    if fmt is None:
        fmt = data.fmt if data.fmt in _WIDTH else "LDFI"  # type: ignore[assignment]
    if fmt not in _WIDTH:
        raise CrgError(f"{path}: format {fmt!r} not supported for writing; use LRFI or LDFI")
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
    if data.options:
        out.append("$ROAD_CRG_OPTS")
        out.extend(f"{k} = {v}" for k, v in data.options.items())
        out.append("$")
    if data.modifiers is not None:
        out.append("$ROAD_CRG_MODS")
        out.extend(f"{k} = {v}" for k, v in data.modifiers.items())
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
    """Road grid (s = u, y = -v) of a CRG data set, modifiers applied (see module docstring)."""
    surf = crg_surface(data)
    label = data.source or f"CRG {name!r}"
    z = surf.z
    missing = np.isnan(z)
    if missing.any():
        i = int(np.flatnonzero(missing.any(axis=1))[0])
        mode = surf.modifiers.get("GRID_NAN_MODE")
        why = ("GRID_NAN_MODE = 0 keeps them" if mode == 0.0 else
               "the $ROAD_CRG_MODS block has no GRID_NAN_MODE" if mode is None else
               "the cross section has no valid height")
        raise CrgError(f"{label}: {int(missing.sum())} missing heights remain, first in cross "
                       f"section {i} (u = {surf.u[i]:g}): {why}")
    v = surf.v
    du = surf.du
    steps = np.diff(v)
    dv = float(np.round((v[-1] - v[0]) / (v.shape[0] - 1), 12))
    if not np.allclose(steps, dv, rtol=1e-9, atol=1e-12):
        dv = float(steps.min())
        nv = round((v[-1] - v[0]) / dv) + 1
        vu = v[0] + dv * np.arange(nv)
        z = np.array([np.interp(vu, v, row) for row in z])
        v = vu
    y = -v[::-1]
    zg = np.ascontiguousarray(z[:, ::-1])
    return RoadGrid(z=zg, s0=float(surf.u[0]), ds=du, y0=float(y[0]), dy=dv,
                    curvature=surf.curvature, name=name)


def road_to_crg(grid: RoadGrid, comment: str = "", fmt: CrgFormat = "LRFI") -> CrgData:
    """CRG data set of a road grid (inverse of :func:`crg_to_road`); an empty modifier block
    keeps OpenCRG readers from moving the heights (no default reference point)."""
    u = grid.s
    v = np.round(-grid.y[::-1], 12) + 0.0  # + 0.0: no "-0.0" long section
    z = grid.z[:, ::-1].copy()
    phi = None
    if np.any(grid.curvature != 0.0):
        # heading at the nodes (trapezoidal integral of the curvature), then per segment: phi_i
        # is the heading of the segment from row i-1 to i, the mean of its end headings
        k = grid.curvature
        h = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * grid.ds)])
        phi = np.concatenate([[0.0], 0.5 * (h[1:] + h[:-1])])
    return CrgData(u=u, v=v, z=z, phi=phi, comment=comment or f"road {grid.name}", fmt=fmt,
                   modifiers={})


def load_crg_road(path: str | Path) -> RoadGrid:
    """Read an OpenCRG file straight into a :class:`RoadGrid` (named after the file)."""
    p = Path(path)
    return crg_to_road(read_crg(p), name=p.stem)
