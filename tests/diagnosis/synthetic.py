"""Analytic test models for the diagnosis core: a damped oscillator's band energies and a set
of synthetic "discrepancy" families with different functional forms."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from coach_rig_ros.diagnosis.doe import Factor
from coach_rig_ros.diagnosis.sensitivity import EvaluatedHypothesis

BANDS = ((0.0, 3.0), (3.0, 8.0), (8.0, 12.0), (12.0, 20.0), (20.0, 45.0))
F0_HZ = 10.0
_freq = np.linspace(0.0, 45.0, 9001)


def oscillator_band_energies(zeta: float, stiffness_scale: float) -> np.ndarray:
    r"""Band energies of displacement [m^2] and acceleration [(m/s^2)^2] of a unit-mass SDOF
    oscillator under unit white force PSD: :math:`|H|^2 = 1/((\omega_n^2-\omega^2)^2 +
    (2\zeta\omega_n\omega)^2)`, :math:`f_n = f_0\sqrt{s}`; shape ``(2, n_bands)``."""
    wn = 2 * np.pi * F0_HZ * np.sqrt(stiffness_scale)
    w = 2 * np.pi * _freq
    h2 = 1.0 / ((wn ** 2 - w ** 2) ** 2 + (2 * zeta * wn * w) ** 2)
    out = np.empty((2, len(BANDS)))
    for b, (lo, hi) in enumerate(BANDS):
        m = (_freq >= lo) & (_freq <= hi)
        out[0, b] = np.trapezoid(h2[m], _freq[m])
        out[1, b] = np.trapezoid(w[m] ** 4 * h2[m], _freq[m])
    return out


OSC_FACTORS = (Factor("zeta", 0.01, 0.2, "log"), Factor("stiffness_scale", 0.5, 2.0, "log"))


def oscillator_hypothesis(measured: np.ndarray) -> EvaluatedHypothesis:
    """Residuals: log band-energy ratios sim/meas of both outputs (10 values)."""
    def evaluate(p: Mapping[str, float]) -> np.ndarray:
        e = oscillator_band_energies(p["zeta"], p["stiffness_scale"])
        return np.log(e / measured).ravel()
    return EvaluatedHypothesis("oscillator", OSC_FACTORS, evaluate, nominal=(0.03, 1.0))


T = np.linspace(0.0, 1.0, 120)
Shape = Callable[[np.ndarray], np.ndarray]

# family -> (factors, nominal, discrepancy(theta)); every family is 0 at its nominal: a step,
# a Gaussian bump of free location, a fixed-frequency wave of free phase, an exponential decay
# of free time constant
FAMILIES: dict[str, tuple[tuple[Factor, ...], tuple[float, ...], Shape]] = {
    "step": ((Factor("a", -1.0, 1.0),), (0.0,),
             lambda th: th[0] * (T >= 0.5)),
    "bump": ((Factor("a", -1.0, 1.0), Factor("mu", 0.1, 0.9)), (0.0, 0.5),
             lambda th: th[0] * np.exp(-((T - th[1]) / 0.12) ** 2)),
    "wave": ((Factor("a", -1.0, 1.0), Factor("b", -1.0, 1.0)), (0.0, 0.0),
             lambda th: th[0] * np.sin(6 * np.pi * T) + th[1] * np.cos(6 * np.pi * T)),
    "decay": ((Factor("a", -1.0, 1.0), Factor("tau", 0.05, 1.0, "log")), (0.0, 0.2236),
              lambda th: th[0] * np.exp(-T / th[1])),
}


def family_hypothesis(name: str, observed: np.ndarray) -> EvaluatedHypothesis:
    """Residual = observed discrepancy minus the family's model of it."""
    factors, nominal, shape = FAMILIES[name]

    def evaluate(p: Mapping[str, float]) -> np.ndarray:
        th = np.array([p[f.name] for f in factors])
        return observed - shape(th)
    return EvaluatedHypothesis(name, factors, evaluate, nominal=nominal)


def pair_hypothesis(a: str, b: str, observed: np.ndarray) -> EvaluatedHypothesis:
    """Two families at once (parameters prefixed by the family name)."""
    fa, na, sa = FAMILIES[a]
    fb, nb, sb = FAMILIES[b]
    factors = tuple(Factor(f"{a}.{f.name}", f.low, f.high, f.scale) for f in fa) + tuple(
        Factor(f"{b}.{f.name}", f.low, f.high, f.scale) for f in fb)

    def evaluate(p: Mapping[str, float]) -> np.ndarray:
        th = np.array([p[f.name] for f in factors])
        return observed - sa(th[:len(fa)]) - sb(th[len(fa):])
    return EvaluatedHypothesis(f"{a}+{b}", factors, evaluate, nominal=na + nb)


# --- thesis 3.4 analogue: banded modal damping (nested-IF CRATIO) of a 5-mode, 4-channel model
MODE_HZ = np.array([6.0, 11.0, 17.0, 26.0, 38.0])
PARTICIPATION = np.random.default_rng(0).uniform(0.3, 1.0, (4, MODE_HZ.size))
_f_modal = np.linspace(0.1, 45.0, 4000)


def banded_zeta(r1: float, r2: float, r3: float = 0.18, r4: float = 0.24) -> np.ndarray:
    """Thesis damping expression #2: DAMP_RATIO_1 below 10 Hz, _2 10-20, _3 20-40, _4 40-200."""
    return np.select([MODE_HZ < 10, MODE_HZ < 20, MODE_HZ < 40, MODE_HZ < 200],
                     [r1, r2, r3, r4], 1.0)


def modal_frf(r1: float, r2: float) -> np.ndarray:
    r"""``(n_freq, 4)`` receptances :math:`\sum_m \phi_{jm} / (\omega_m^2 - \omega^2 +
    2 i \zeta_m \omega_m \omega)`."""
    z = banded_zeta(r1, r2)
    w = 2 * np.pi * _f_modal[:, None]
    wm = 2 * np.pi * MODE_HZ[None, :]
    return (1.0 / (wm ** 2 - w ** 2 + 2j * z * wm * w)) @ PARTICIPATION.T


def modal_band_energies(H: np.ndarray) -> np.ndarray:
    """``(4, n_bands)`` band energies of :math:`|H|^2` under unit white input."""
    P = np.abs(H) ** 2
    out = np.empty((H.shape[1], len(BANDS)))
    for b, (lo, hi) in enumerate(BANDS):
        m = (lo <= _f_modal) & (_f_modal <= hi)
        out[:, b] = np.trapezoid(P[m], _f_modal[m], axis=0)
    return out


def modal_tddi(H_meas: np.ndarray, H_sim: np.ndarray) -> np.ndarray:
    r"""TDDI per channel for a common white input (Parseval):
    :math:`\sqrt{\int |H_m - H_s|^2 df / \int |H_m|^2 df}`."""
    return np.sqrt(np.sum(np.abs(H_meas - H_sim) ** 2, axis=0)
                   / np.sum(np.abs(H_meas) ** 2, axis=0))
