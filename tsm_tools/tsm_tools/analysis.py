"""Tracking-error measures."""

from __future__ import annotations

import numpy as np


def mse(y: np.ndarray, y_r: np.ndarray) -> float:
    """Mean square of y − y_r over every sample given [rad²]."""
    y, y_r = np.asarray(y, dtype=float), np.asarray(y_r, dtype=float)
    if y.shape != y_r.shape or y.size == 0:
        raise ValueError(f'mse needs two equal, non-empty series (got {y.shape} and {y_r.shape})')
    return float(np.mean((y - y_r) ** 2))
