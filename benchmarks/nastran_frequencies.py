"""This project's natural frequencies of pyNastran's stored decks against Nastran's own.

For every model in ``tests/data/nastran/frequencies.json``: import the deck with
:func:`coach_rig_ros.structure.nastran.import_bdf` (mass convention of the deck, like Nastran),
solve with ``eigsh`` shift-invert, and print ours, Nastran's and the error of each elastic mode
(rigid-body modes listed but not compared). Run:
``COACH_RIG_LAB_DATA=/path/to/lab-data .venv/bin/python benchmarks/nastran_frequencies.py``.

The decks are third-party files, not in the repository; they are looked up as the tests do
(``tests/lab_data.py``: ``$COACH_RIG_LAB_DATA/nastran/``, then ``../shared/lab-data/nastran/``
beside the clone; sources and SHA-256s in ``tests/data/nastran/``). Models whose deck (or an
INCLUDE file of it) is absent are named and skipped; with none present the script says so and
exits 0.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coach_rig_ros.structure.nastran import import_bdf, natural_frequencies  # noqa: E402
from tests.lab_data import find_lab_folder, lab_dirs, lab_manifest  # noqa: E402

DATA = ROOT / "tests" / "data" / "nastran"


def compare(deck: Path, entry: dict) -> tuple[np.ndarray, np.ndarray, int]:
    """(ours, Nastran's, rigid count) for one model of ``frequencies.json``."""
    nas = np.asarray(entry["cycles_hz"], dtype=float)
    model = import_bdf(deck)
    ours = natural_frequencies(model, n_modes=nas.size)
    return ours, nas, int(entry["n_rigid"])


def main() -> None:
    doc = json.loads((DATA / "frequencies.json").read_text())
    missing = []
    for name, entry in doc["models"].items():
        folder, deck_name = entry["deck"].split("/", 1)
        found = find_lab_folder("nastran", folder)
        if found is None:
            missing.append(folder)
            files = [n for n in lab_manifest("nastran") if n.startswith(f"{folder}/")]
            print(f"{name}  skipped: needs {', '.join(files)}")
            continue
        t0 = time.perf_counter()
        ours, nas, nr = compare(found / deck_name, entry)
        print(f"{name}  ({entry['deck']}; Nastran: {entry['results']}; "
              f"{time.perf_counter() - t0:.1f} s)")
        print(f"  {'mode':>4} {'ours [Hz]':>12} {'Nastran [Hz]':>13} {'error %':>9}")
        for k, (a, b) in enumerate(zip(ours, nas, strict=True), 1):
            err = "rigid" if k <= nr else f"{100 * (a / b - 1):+9.4f}"
            print(f"  {k:4d} {a:12.4f} {b:13.4f} {err:>9}")
    if missing:
        env = "" if os.environ.get("COACH_RIG_LAB_DATA") else "; COACH_RIG_LAB_DATA is not set"
        print(f"{len(missing)} of {len(doc['models'])} models not compared ({', '.join(missing)}):"
              f" their third-party decks are not in {', '.join(map(str, lab_dirs('nastran')))}"
              f"{env} (sources: tests/data/nastran/README.md)")


if __name__ == "__main__":
    main()
