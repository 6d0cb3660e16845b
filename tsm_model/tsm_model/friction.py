"""Dynamic friction of a tendon-sheath pair, eq. (1) of Do et al.

    F   = k_x·φ·x_i + k_ζ·ζ + υ·ẋ_i + F_0
    ζ̇   = ρ·(ẋ_i − σ·|ẋ_i|·|ζ|^(n−1)·ζ + (σ−1)·ẋ_i·|ζ|^n)
    φ   = (e^(2ẋ_i) + tanh(x_i)·tanh(ẍ_i)) / (e^(2ẋ_i) + 1)

The configuration factor s_c scales the coefficients of F (docs/design.md §3).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tsm_model.engine import kernel


class FrictionCoeffs(NamedTuple):
    """Coefficients of eq. (1); the paper's identified values are in tsm_plant.friction."""

    k_x: float
    rho: float
    n: float
    sigma: float
    k_zeta: float
    upsilon: float
    F_0: float


@kernel(inline=True)
def shape_factor(x: float, xd: float, xdd: float) -> float:
    """φ of eq. (1), overflow-safe: φ = s + tanh(x)·tanh(ẍ)·(1 − s), s = (1 + tanh ẋ)/2."""
    s = 0.5 * (1.0 + math.tanh(xd))
    return s + math.tanh(x) * math.tanh(xdd) * (1.0 - s)


@kernel(inline=True)
def zeta_rate(p: FrictionCoeffs, zeta: float, xd: float) -> float:
    """ζ̇ of eq. (1)."""
    az = abs(zeta)
    azn1 = az ** (p.n - 1.0)
    return p.rho * (xd - p.sigma * abs(xd) * azn1 * zeta + (p.sigma - 1.0) * xd * azn1 * az)


@kernel(inline=True)
def friction_force(p: FrictionCoeffs, x: float, xd: float, xdd: float, zeta: float,
                   scale: float) -> float:
    """F of eq. (1), its coefficients scaled by the sheath-configuration factor s_c."""
    phi = shape_factor(x, xd, xdd)
    return scale * (p.k_x * phi * x + p.k_zeta * zeta + p.upsilon * xd + p.F_0)
