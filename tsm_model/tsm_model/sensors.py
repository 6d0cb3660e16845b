"""What the rig's sensors and sheath do to the signals: quantized encoders, s_c(t).

Encoder (docs/design.md §4): count = floor((angle + φ_0)/Δx) − floor(φ_0/Δx), Δx =
2π/(quadrature·cpr), φ_0 the grating's sub-count phase at power-up.

Sheath configuration (capstan law, docs/design.md §3):
    s_c(t) = (1 − e^(−μ·Θ(t))) / (1 − e^(−μ·Θ_0)),
Θ fixed at Θ_0, or a seeded sum of slow sinusoids inside [Θ_min, Θ_max]:
Θ(t) = mid + half·Σ a_k·sin(ω_k·t + φ_k).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tsm_model.engine import kernel


class ConfigurationCoeffs(NamedTuple):
    varied: bool
    mu: float
    theta_0: float
    norm: float       # 1 − e^(−μ·Θ_0)
    mid: float        # (Θ_max + Θ_min)/2
    half: float       # (Θ_max − Θ_min)/2


@kernel(inline=True)
def bend_angle(c: ConfigurationCoeffs, tones, t: float) -> float:
    """Θ(t) [rad]; ``tones`` rows are (ω_k, φ_k, a_k)."""
    if not c.varied:
        return c.theta_0
    w = 0.0
    for k in range(len(tones)):
        w += tones[k][2] * math.sin(tones[k][0] * t + tones[k][1])
    return c.mid + c.half * w


@kernel(inline=True)
def configuration_scale(c: ConfigurationCoeffs, tones, t: float) -> float:
    """s_c(t)."""
    if not c.varied:
        return 1.0
    return (1.0 - math.exp(-c.mu * bend_angle(c, tones, t))) / c.norm


@kernel(inline=True)
def encoder_count(angle: float, phase: float, resolution: float, zero: int) -> int:
    """Counts since power-up of an incremental encoder at ``angle``."""
    return math.floor((angle + phase) / resolution) - zero
