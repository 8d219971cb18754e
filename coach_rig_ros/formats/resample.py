"""Sample rates: comparison, snapping of printed rates, and rational-ratio resampling.

Resampling from :math:`f_{in}` to :math:`f_{out}` uses polyphase filtering
(:func:`scipy.signal.resample_poly`): with :math:`f_{out}/f_{in} = p/q` in lowest terms, the
signal is up-sampled by ``p`` (zero insertion), low-pass filtered by a Kaiser-windowed FIR
(scipy's default window ``("kaiser", 5.0)``, cut-off :math:`\\min(1, p/q)\\cdot f_{in}/2`, so it
also anti-aliases when down-sampling) and decimated by ``q``. The output has
:math:`\\lceil n\\,p/q \\rceil` samples, the first at the same instant as the input's first
sample. ``padtype="line"`` extends each channel by its end-point line before filtering, which
avoids the start/end transients of zero padding. The ratio must be rational with
``q <= MAX_DENOMINATOR`` (every practical pair: 512/1000 = 64/125, 204.8/512 = 2/5); otherwise
:class:`ResampleError` asks for another rate rather than silently interpolating.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from scipy import signal

from coach_rig_ros.errors import CoachRigError
from coach_rig_ros.timehistory import TimeHistory

MAX_DENOMINATOR = 1000
RATE_RTOL = 1e-9
"""Two rates are the same when they differ by less than this relative amount."""


class ResampleError(CoachRigError):
    """Sample-rate ratio not usable for polyphase resampling."""


def snap_rate(rate: float, rtol: float = 1e-6) -> float:
    """``rate`` [Hz] snapped to the nearest multiple of 0.001 Hz if within ``rtol`` relative.

    Rates computed from printed intervals (RPC III ``DELTA_T = 4.882812E-03``, CSV time columns)
    carry print/round-off error: 1/4.882812e-3 = 204.80002 Hz -> 204.8 Hz.
    """
    snapped = round(rate, 3)
    return snapped if snapped > 0 and abs(snapped - rate) <= rtol * rate else rate


def same_rate(a: float, b: float) -> bool:
    """Whether rates ``a`` and ``b`` are equal within :data:`RATE_RTOL`."""
    return abs(a - b) <= RATE_RTOL * max(abs(a), abs(b))


def rational_ratio(rate_in: float, rate_out: float, source: str = "") -> Fraction:
    """``rate_out / rate_in`` as a fraction ``p/q`` with ``q <= MAX_DENOMINATOR``.

    Raises:
        ResampleError: the ratio is not (within 1e-9 relative) such a fraction.
    """
    where = f"{source}: " if source else ""
    if not (rate_in > 0 and rate_out > 0 and np.isfinite(rate_in) and np.isfinite(rate_out)):
        raise ResampleError(f"{where}sample rates must be finite and > 0, got {rate_in} -> "
                            f"{rate_out}")
    exact = rate_out / rate_in
    frac = Fraction(exact).limit_denominator(MAX_DENOMINATOR)
    if abs(float(frac) - exact) > 1e-9 * exact or frac.numerator > 100 * MAX_DENOMINATOR:
        raise ResampleError(f"{where}cannot resample {rate_in:g} Hz -> {rate_out:g} Hz: ratio "
                            f"{exact:.12g} is not a fraction p/q with q <= {MAX_DENOMINATOR}; "
                            f"choose a rate with a simple ratio")
    return frac


def resample(th: TimeHistory, rate: float) -> TimeHistory:
    """``th`` resampled to ``rate`` [Hz] by polyphase filtering (see module docstring).

    Returns ``th`` itself when the rates are already the same.
    """
    if same_rate(th.sample_rate, rate):
        return th
    frac = rational_ratio(th.sample_rate, rate, th.source)
    p, q = frac.numerator, frac.denominator
    if th.n_samples == 0:
        data = np.zeros((0, len(th.names)))
    else:
        data = signal.resample_poly(th.data, p, q, axis=0, padtype="line")
    return TimeHistory(th.names, th.units, float(rate), data, th.start_time_ns, th.source)
