"""Write the derived OpenCRG test files (``mods/``) from the official samples.

The derived files of ``README.md`` (section *Derived files*) are made from three of the
OpenCRG samples by two kinds of edit, both done here on the sample's text: a ``$ROAD_CRG_MODS``
block inserted before ``$KD_Definition`` (with a separator line like the sample's own), and
data fields replaced by the formatted-interchangeable NaN placeholder `` *missing*`` (10
characters, the field width). A comment line before ``$$$$`` says what each file was derived
from. They are data derived from third-party data, so they are written beside the samples
(the lab-data folder, ``tests/lab_data.py``), never into the repository; ``sha256.json`` holds
the SHA-256 of what this script writes.

Run: ``python tests/data/opencrg/derive_mods.py [LAB_DATA_DIR]`` (default: the first folder of
``tests/lab_data.lab_dirs("opencrg")`` that holds the samples).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

from tests.lab_data import lab_dirs

MISSING = " *missing*"
"""The NaN placeholder of a formatted real field (10 characters)."""

NAN_FIELDS = {3: (4,), 4: (1,), 5: (7,), 6: (2, 3), 9: (1, 2), 12: (6, 7), 15: (3, 4, 5)}
"""Data line (1-based, after ``$$$$``) -> its fields (1-based) replaced by :data:`MISSING`:
interior points, both edges and runs."""

DERIVED = {
    "mods/mods_scale_offset.crg": ("handmade_curved_banked_sloped.crg", False, (
        "SCALE_Z_GRID = 2.0", "SCALE_SLOPE = 0.5", "SCALE_BANKING = 1.5",
        "REFLINE_OFFSET_X = 10.0", "REFLINE_OFFSET_Y = -5.0", "REFLINE_OFFSET_Z = 0.25",
        "REFLINE_OFFSET_PHI = 0.3", "REFLINE_ROTCENTER_X = 2.0", "REFLINE_ROTCENTER_Y = 1.0",
        "GRID_NAN_MODE = 2", "GRID_NAN_OFFSET = 0.01")),
    "mods/mods_refpoint.crg": ("handmade_circle.crg", False, (
        "REFPOINT_U_FRACTION = 0.5", "REFPOINT_U_OFFSET = 5.0", "REFPOINT_V = 0.5",
        "REFPOINT_X = 100.0", "REFPOINT_Y = 50.0", "REFPOINT_Z = 2.0", "REFPOINT_PHI = 1.0")),
    "mods/mods_scale_geometry.crg": ("handmade_arc.crg", False, (
        "SCALE_LENGTH = 1.25", "SCALE_WIDTH = 0.8", "SCALE_CURVATURE = 0.5", "REFPOINT_U = 10.0",
        "REFPOINT_V_FRACTION = 0.5", "REFPOINT_V_OFFSET = 0.1")),
    "mods/nan_default.crg": ("handmade_straight.crg", True, ()),
    "mods/nan_set_offset.crg": ("handmade_straight.crg", True, (
        "GRID_NAN_MODE = 1", "GRID_NAN_OFFSET = -0.05")),
    "mods/nan_keep_last_sloped.crg": ("handmade_straight.crg", True, (
        "GRID_NAN_MODE = 2", "REFPOINT_Z = 0.5")),
}
"""Derived file -> (sample, with the missing fields, modifier lines)."""

SEPARATOR = "$!" + "*" * 70


def derive(sample_text: str, sample: str, missing: bool, mods: tuple[str, ...]) -> str:
    """The derived file's text from the sample's (module docstring)."""
    lines = sample_text.splitlines()
    data = next(i for i, s in enumerate(lines) if s.startswith("$$$$"))
    if missing:
        for n, fields in NAN_FIELDS.items():
            row = list(lines[data + n])
            for f in fields:
                row[10 * (f - 1):10 * f] = MISSING
            lines[data + n] = "".join(row)
    what = [f"* derived for coach_rig_ros's tests from {sample} (OpenCRG 1.2.0 sample):"]
    what.append("* " + ("; ".join(mods) if mods else "no modifier block")
                + ("; fields replaced by *missing*" if missing else ""))
    lines[data:data] = what
    if mods:
        kd = next(i for i, s in enumerate(lines) if s.startswith("$KD_Definition"))
        lines[kd:kd] = ["$ROAD_CRG_MODS", *mods, SEPARATOR]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    roots = [Path(args[0]) / "opencrg"] if args else lab_dirs("opencrg")
    root = next((r for r in roots if (r / "handmade_straight.crg").is_file()), None)
    if root is None:
        print(f"no OpenCRG samples in {', '.join(map(str, roots))}")
        return 1
    for name, (sample, missing, mods) in DERIVED.items():
        text = derive((root / sample).read_text(encoding="latin-1"), sample, missing, mods)
        out = root / name
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="latin-1")
        print(f"{out} ({len(text.encode('latin-1'))} B)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
