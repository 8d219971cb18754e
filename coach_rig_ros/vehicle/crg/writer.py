r"""OpenCRG writer (ASCII ``LRFI``/``LDFI``): :func:`write_crg`, the field text
:func:`format_value` and what a reader sees of it, :func:`quantize`.

**Precision.** The writer prints each value with the most digits its field holds: LRFI fixed-point
``%10.{8-k}f`` for a value with ``k`` integer digits (7 decimals = 0.1 µm for |z| < 10 m), LDFI
``%20.13e`` (14 significant digits, below the 15 that decimal → double → decimal preserves).
Reading a written file therefore returns exactly ``float(text)`` of each printed value, and
writing what was read reproduces the file byte for byte.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coach_rig_ros.vehicle.crg.data import _PER_RECORD, _WIDTH, CrgData, CrgError, CrgFormat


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
