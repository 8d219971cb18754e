r"""OpenCRG reader (:func:`read_crg`): ASCII ``LRFI``/``LDFI``, binary ``KRBI``/``KDBI``/
``LRBI``/``LDBI``, as the C API's ``crgLoader.c`` reads them.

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
  ``$ROAD_CRG_MODS`` (modifiers, applied: see :mod:`coach_rig_ros.vehicle.crg.modifiers`).
  ``$ROAD_CRG_FILE`` references are refused.

**Data formats** ``#:`` ``[L|K][R|D][F|B]I``: ``LRFI`` 10-character fields, 8 per 80-column line,
``LDFI`` 20-character fields, 4 per line, each cross section starting on a new line; a field
starting with ``*`` is missing (NaN), except ``**unused**`` which the C API reads as 0.
``KRBI`` / ``KDBI`` binary big-endian IEEE real32 / real64, one record of ``n_channels`` values per
cross section, records back to back (``L..BI``: each record padded to a multiple of 80 bytes);
NaN is missing. The binary block starts after the ``$$$$`` line's line end; its record count is
``round((END_U - START_U) / du) + 1`` when ``END_U`` is given (trailing padding is ignored).
Compact ASCII (``KRFI``/``KDFI``) is refused.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coach_rig_ros.vehicle.crg.data import _BINARY, _FORMATS, _PER_RECORD, _WIDTH, CrgData, CrgError

_SECTIONS = ("CT", "ROAD_CRG", "KD_DEFINITION", "ROAD_CRG_OPTS", "ROAD_CRG_MODS", "ROAD_CRG_MPRO")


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
