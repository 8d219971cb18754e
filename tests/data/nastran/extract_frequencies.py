"""Regenerate ``frequencies.json`` from a pyNastran checkout (provenance of the test oracle).

Usage: ``python tests/data/nastran/extract_frequencies.py PYNASTRAN_CHECKOUT [COMMIT]``.
Reads Nastran's own results stored in that repository — the first
``R E A L   E I G E N V A L U E S`` table of each F06 (column CYCLES), or the eigenvalues of
the OP2's eigenvector table (read with pyNastran) where no F06 is stored — and writes them
next to this script. Not used by the tests.

The decks themselves are lab files (``$COACH_RIG_LAB_DATA/nastran/<folder>/``, found by
``tests/lab_data.py``), not in the repository: ``deck`` in the JSON is relative to that folder.
The script first checks that the checkout's decks (and INCLUDE files), beside each result file,
are the lab files ``sha256.json`` lists, so the frequencies belong to the decks the tests use.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from tests.lab_data import lab_manifest  # noqa: E402

MODELS = {
    # name: (deck in the nastran lab-data folder, results in pyNastran's repository (the deck
    # and its INCLUDE files lie beside them there), rigid-body modes)
    "plate_py": ("plate_py/plate_py.dat", "models/plate_py/plate_py.op2", 6),
    "bah_plane": ("bah_plane/bah_plane.bdf", "models/aero/bah_plane/bah_plane.f06", 2),
    "beam_modes": ("beam_modes/beam_modes.dat", "models/beam_modes/beam_modes.f06", 0),
    "goland": ("goland/goland_final_test.bdf",
               "models/bugs/msc_dscmcol/goland_final_test.f06", 0),
    "flutter_0012": ("flutter_0012/0012_flutter.bdf",
                     "models/aero/2_mode_flutter/0012_flutter.f06", 0),
    "pt145": ("pt145/pt145.bdf", "models/aero/pt145.f06", 0),
}


def f06_cycles(path: Path) -> tuple[list[float], str]:
    """CYCLES column of the first real-eigenvalue table, and the solver's version line."""
    lines = path.read_text(errors="replace").splitlines()
    heads = (re.search(r"((?:MSC|NX|SIMCENTER)?[ .]?NASTRAN\s+\S+)\s+PAGE", ln, re.IGNORECASE)
             for ln in lines)
    version = next((h.group(1).strip() for h in heads if h), "")
    start = next(i for i, ln in enumerate(lines) if "R E A L   E I G E N V A L U E S" in ln)
    out: list[float] = []
    for ln in lines[start + 1:]:
        p = ln.split()
        if len(p) == 7 and p[0].isdigit() and p[1].isdigit():
            out.append(float(p[4]))
        elif out:
            break
    return out, f"{version} (F06)"


def op2_cycles(path: Path) -> list[float]:
    import numpy as np

    if not hasattr(np, "in1d"):
        np.in1d = np.isin
    from pyNastran.op2.op2 import read_op2

    op2 = read_op2(str(path), debug=None, build_dataframe=False)
    vec = next(iter(op2.eigenvectors.values()))
    return [math.sqrt(max(float(e), 0.0)) / (2 * math.pi) for e in vec.eigns]


def check_decks(root: Path) -> None:
    """Exit naming the file if a lab file of a model differs from the checkout's copy."""
    sha = lab_manifest("nastran")
    for deck, res, _ in MODELS.values():
        folder = deck.split("/", 1)[0]
        for rel, want in sha.items():
            if rel.startswith(f"{folder}/"):
                src = root / Path(res).parent / Path(rel).name
                got = hashlib.sha256(src.read_bytes()).hexdigest() if src.is_file() else "absent"
                if got != want:
                    sys.exit(f"{src}: SHA-256 {got}, the lab file {rel} has {want}")


def main(checkout: str, commit: str | None = None) -> None:
    root = Path(checkout)
    check_decks(root)
    out = {}
    for name, (deck, res, n_rigid) in MODELS.items():
        if res.endswith(".f06"):
            hz, version = f06_cycles(root / res)
        else:
            hz, version = op2_cycles(root / res), "OP2 (eigenvector table eigenvalues)"
        out[name] = {"deck": deck, "results": res, "solver": version, "n_rigid": n_rigid,
                     "cycles_hz": hz}
    try:
        commit = commit or subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], text=True,
                                capture_output=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    doc = {"source": "https://github.com/SteveDoyle2/pyNastran", "commit": commit,
           "models": out}
    (HERE / "frequencies.json").write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
