r"""``clipping``: a saturated channel (truth only, on the outputs).

A transducer amplifier or DAQ input range set too small clips the signal at
:math:`\pm c`: the recorded value is :math:`\mathrm{clip}(y, -c, c)` with
:math:`c` = ``level`` times the channel's rms over the record (so the effect means the same on
any channel). A clipped channel loses peak energy and gains harmonics, in one channel only --
which no model extension describes (a rotated sensor redistributes energy between the three
axes of its triad, it does not clip): an out-of-family effect for the open-world suite. It acts
on the recorded outputs alone, and needs the whole record (its rms), so it is applied after the
run (``after_run``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from coach_rig_ros.families import base


def clip_channel(data: np.ndarray, column: int, level: float) -> None:
    """In place: column ``column`` of ``data`` clipped at +-``level`` x its rms."""
    x = data[:, column]
    c = level * float(np.sqrt(np.mean(x ** 2)))
    data[:, column] = np.clip(x, -c, c)


class Clipping(base.Family):
    name = "clipping"
    order = 120
    level = "sensor"
    summary = ("a saturated channel: the recorded signal clipped at +-level x its rms (an "
               "amplifier or input range set too small)")
    shows_on = "that channel only: its peaks (pseudo-damage) and its energy above the clip"
    params = (base.EffectParam("channel", "-", "ACFNHZ", "the clipped channel", kind="str"),
              base.EffectParam("level", "-", 1.5, "clip level, multiple of the channel's "
                               "rms", minimum=0.1))
    diagnosable = False
    after_run = True

    def output_only(self, effect: base.Effect) -> bool:
        return True

    def apply_to_outputs(self, history: Any, effects: Sequence[base.Effect]) -> Any:
        data = np.array(history.data, dtype=np.float64, copy=True)
        names = list(history.names)
        for e in effects:
            ch = str(e["channel"])
            if ch not in names:
                raise base.EffectError(f"clipping effect: no channel {ch!r} in "
                                       f"{history.source or 'the history'}")
            clip_channel(data, names.index(ch), float(e["level"]))
        return dataclasses.replace(history, data=data)


FAMILY = Clipping()
