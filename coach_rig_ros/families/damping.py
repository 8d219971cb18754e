"""``damping``: the body's structural (modal) damping law.

Truth: the modal damping ratios follow the banded nested-IF CRATIO law (thesis expression #2)
with ratios r1..r4 in 0-10 / 10-20 / 20-40 / 40-200 Hz and ``above`` beyond, instead of the
nominal law (:mod:`coach_rig_ros.structure.damping`).

Diagnosis: one overall level, every band ratio 0.01 x ``scale`` (``scale`` 0.25-40, log;
``scale`` = 1 is 1 %, the nominal ``adams_default`` below 100 Hz), ``above`` = 0.1. It is
**not** exactly nested: the nominal law's 10 % for modes in 100-200 Hz and 100 % above 1 kHz
cannot be written with the effect's fixed band edges (10/20/40/200 Hz), and on a noise-only bag
the difference is visible at the noise level (RSS 10.0 at ``scale`` 1 vs 9.4 nominal, small
model, 20 s). So its ``nominal`` is None: the selection applies the AICc margin alone (no
nested F-test) and LM starts at the range centre (``scale`` 3.2). Always plausible (the
thesis's primary suspect; global, one parameter). When the one level lacks fit, the
four-ratio banded law ``damping:banded`` (r1..r4 each 0.25-40 %, log; 10 % above 200 Hz) is
the refinement (fitted by the thesis's CCF route, 3.4).
"""

from __future__ import annotations

from coach_rig_ros.families import base

NOMINAL_DAMPING_RATIO = 0.01
"""The nominal law's ratio below 100 Hz; ``scale`` multiplies it."""
BAND_EDGES_HZ = (10.0, 20.0, 40.0, 200.0)
BANDED = "damping:banded"
"""The refinement's hypothesis name."""
RATIOS = ("r1", "r2", "r3", "r4")


class Damping(base.Family):
    name = "damping"
    order = 10
    level = "damping"
    summary = ("structural damping: the body's modal damping ratios follow the banded "
               "nested-IF CRATIO law (thesis expression #2) with ratios r1..r4 in "
               "0-10/10-20/20-40/40-200 Hz and 'above' beyond, instead of the nominal law")
    shows_on = ("body accelerations and strains at body resonances (3-45 Hz) lose energy when "
                "the ratios exceed the nominal 1 %")
    params = (base.EffectParam("r1", "-", 0.034, "damping ratio of modes below 10 Hz", minimum=0.0),
              base.EffectParam("r2", "-", 0.092, "damping ratio 10-20 Hz", minimum=0.0),
              base.EffectParam("r3", "-", 0.27, "damping ratio 20-40 Hz", minimum=0.0),
              base.EffectParam("r4", "-", 0.211, "damping ratio 40-200 Hz", minimum=0.0),
              base.EffectParam("above", "-", 1.0, "damping ratio above 200 Hz", minimum=0.0))

    def apply(self, parts: base.ModelParts, effect: base.Effect, index: int) -> base.ModelParts:
        from coach_rig_ros.structure.damping import DampingLaw

        law = DampingLaw(kind="banded", band_edges_hz=BAND_EDGES_HZ,
                         band_ratios=tuple(float(effect[r]) for r in RATIOS),
                         above_ratio=float(effect["above"]))
        return parts.replace(damping=law)

    def extensions(self, ctx: base.ExtensionContext) -> tuple[base.Extension, ...]:
        return (base.Extension("damping", self.name, (base.log_factor("scale", 0.25, 40.0),), None,
                               fixed=(("above", 0.1),),
                               derived=tuple((r, "scale", NOMINAL_DAMPING_RATIO) for r in RATIOS)),)

    def plausible(self, evidence: base.Evidence) -> bool:
        return True

    def refinement(self, cause: str) -> base.Extension | None:
        if cause != self.name:
            return None
        return banded_damping()


def banded_damping() -> base.Extension:
    """The thesis's banded damping law (expression #2) as a four-parameter extension:
    ratios ``r1..r4`` of the 0-10 / 10-20 / 20-40 / 40-200 Hz modes, each 0.25-40 % (log),
    10 % above 200 Hz."""
    return base.Extension(BANDED, "damping", tuple(base.log_factor(r, 0.0025, 0.4) for r in RATIOS),
                          None, fixed=(("above", 0.1),))


FAMILY = Damping()
