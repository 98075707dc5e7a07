"""Shared discrete filters."""
from __future__ import annotations

import numpy as np
from scipy import signal

from .lti import DiscreteStateSpace


def lowpass_ba(cutoff_hz: float, dt: float, order: int = 3):
    """Discrete Butterworth low-pass ``(b, a)`` (bilinear, pre-warped) at ``cutoff_hz``."""
    return signal.butter(order, cutoff_hz, btype='low', fs=1.0 / dt)


def lowpass_block(cutoff_hz: float, dt: float, order: int = 3) -> DiscreteStateSpace:
    """The same low-pass as a state-space block (SISO)."""
    b, a = lowpass_ba(cutoff_hz, dt, order)
    return DiscreteStateSpace.from_discrete_tf(b, a, dt)


def lowpass_apply(x: np.ndarray, cutoff_hz: float, dt: float, order: int = 3) -> np.ndarray:
    """Causal low-pass of ``x`` along axis 0."""
    b, a = lowpass_ba(cutoff_hz, dt, order)
    return signal.lfilter(b, a, x, axis=0)
