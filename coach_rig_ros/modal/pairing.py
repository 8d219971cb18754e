"""Test-analysis correlation: identified (test) modes paired with the model's modes by MAC.

A test mode and a model mode are candidates when their frequencies are within ``window``
(relative to the model's) and their shapes at the sensors have a MAC of at least ``mac_min``.
Candidates are paired one-to-one, highest MAC first. What is left is reported, not hidden:
test modes with no model partner (a mode the model lacks, a harmonic missed, a local effect),
and model modes that carry at least ``seen_share`` of the response yet found no test partner
(a mode the test did not see: weakly excited, or the model has it where the coach has not).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coach_rig_ros.modal.model import ModelModes
from coach_rig_ros.modal.oma import IdentifiedMode
from coach_rig_ros.modal.shapes import mac_matrix


@dataclass(frozen=True)
class ModePair:
    """Test mode ``test`` paired with model mode ``model`` (indices).

    ``frequency_error``: test / model - 1; ``damping_ratio``: test damping / model damping.
    """

    test: int
    model: int
    mac: float
    frequency_error: float
    damping_ratio: float


@dataclass(frozen=True, eq=False)
class Pairing:
    """Pairs, the unpaired test modes and the unseen model modes, and the full MAC matrix
    (test x model)."""

    pairs: tuple[ModePair, ...]
    unpaired_test: tuple[int, ...]
    unseen_model: tuple[int, ...]
    mac: np.ndarray
    mac_min: float
    window: float
    seen_share: float

    def to_dict(self, test: Sequence[IdentifiedMode], model: ModelModes) -> dict[str, Any]:
        return {"mac_min": self.mac_min, "window": self.window, "seen_share": self.seen_share,
                "pairs": [{"test_frequency_hz": test[p.test].frequency_hz,
                           "model_frequency_hz": float(model.frequency_hz[p.model]),
                           "frequency_error": p.frequency_error,
                           "test_damping": test[p.test].damping,
                           "model_damping": float(model.damping[p.model]),
                           "damping_ratio": p.damping_ratio, "mac": p.mac,
                           "model_group": model.dominant_group(p.model)}
                          for p in self.pairs],
                "unpaired_test_hz": [test[i].frequency_hz for i in self.unpaired_test],
                "unseen_model_hz": [float(model.frequency_hz[j]) for j in self.unseen_model]}


def follow_modes(reference: ModelModes, keys: Sequence[int], other: ModelModes,
                 penalty: float = 5.0) -> np.ndarray:
    """Indices into ``other`` of the modes ``keys`` of ``reference`` (the same coach, one
    parameter changed): for each, the mode of ``other`` that maximises
    MAC - ``penalty`` x |f_other / f_reference - 1| (shapes at the same channels). A mode
    followed through a small change keeps its shape; the frequency term keeps two modes of
    similar shape apart."""
    mac = mac_matrix(reference.shapes[:, list(keys)], other.shapes)
    score = mac - penalty * np.abs(other.frequency_hz[None, :]
                                   / reference.frequency_hz[list(keys), None] - 1.0)
    return np.argmax(score, axis=1)


def pair_modes(test: Sequence[IdentifiedMode], model: ModelModes, mac_min: float = 0.7,
               window: float = 0.15, seen_share: float = 0.02) -> Pairing:
    """Pair ``test`` modes with ``model`` modes (module docstring); shapes must be at the
    same channels in the same order."""
    shapes = (np.stack([m.shape for m in test], axis=1) if test
              else np.zeros((len(model.channels), 0), complex))
    if shapes.shape[0] != model.shapes.shape[0]:
        raise ValueError(f"pair_modes: test shapes have {shapes.shape[0]} channels, the "
                         f"model's {model.shapes.shape[0]}")
    mac = mac_matrix(shapes, model.shapes)
    f_t = np.array([m.frequency_hz for m in test])
    cand = [(mac[i, j], i, j) for i in range(len(test)) for j in range(len(model.frequency_hz))
            if mac[i, j] >= mac_min
            and abs(f_t[i] / model.frequency_hz[j] - 1.0) <= window]
    used_t: set[int] = set()
    used_m: set[int] = set()
    pairs = []
    for m, i, j in sorted(cand, reverse=True):
        if i in used_t or j in used_m:
            continue
        used_t.add(i)
        used_m.add(j)
        pairs.append(ModePair(i, j, float(m), float(f_t[i] / model.frequency_hz[j] - 1.0),
                              float(test[i].damping / model.damping[j])))
    pairs.sort(key=lambda p: test[p.test].frequency_hz)
    unseen = tuple(int(j) for j in np.nonzero(model.observed >= seen_share)[0]
                   if j not in used_m)
    return Pairing(tuple(pairs), tuple(i for i in range(len(test)) if i not in used_t),
                   unseen, mac, mac_min, window, seen_share)


__all__ = ["ModePair", "Pairing", "follow_modes", "pair_modes"]
