"""Dynamic friction of a tendon-sheath pair, eq. (1) of Do et al.

    F   = k_x·φ·x_i + k_ζ·ζ + υ·ẋ_i + F_0
    ζ̇   = ρ·(ẋ_i − σ·|ẋ_i|·|ζ|^(n−1)·ζ + (σ−1)·ẋ_i·|ζ|^n)
    φ   = (e^(2ẋ_i) + tanh(x_i)·tanh(ẍ_i)) / (e^(2ẋ_i) + 1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tsm_msgs_py.params import ParamGroup, spec


@dataclass(frozen=True)
class FrictionParams(ParamGroup):
    """Friction-model coefficients; defaults are the paper's identified values (§IV)."""

    k_x: float = spec(0.01083, doc='stiffness factor separating the hysteresis curves')
    rho: float = spec(54.658, low=0.0, low_open=True, doc='hysteresis shape coefficient rho')
    n: float = spec(2.0458, low=1.0, doc='hysteresis shape exponent n')
    sigma: float = spec(1.58, low=0.5, low_open=True, doc='hysteresis shape coefficient sigma')
    k_zeta: float = spec(0.14368, doc='ratio of the internal state zeta to the friction force')
    upsilon: float = spec(0.02686, doc='viscous coefficient [N·s/rad]')
    F_0: float = spec(0.0099, doc='friction offset [N]')


def shape_factor(x: float, xd: float, xdd: float) -> float:
    """φ of eq. (1), overflow-safe: φ = s + tanh(x)·tanh(ẍ)·(1 − s), s = (1 + tanh ẋ)/2."""
    s = 0.5 * (1.0 + math.tanh(xd))
    return s + math.tanh(x) * math.tanh(xdd) * (1.0 - s)


def zeta_rate(p: FrictionParams, zeta: float, xd: float) -> float:
    """ζ̇ of eq. (1)."""
    az = abs(zeta)
    azn1 = az ** (p.n - 1.0)
    return p.rho * (xd - p.sigma * abs(xd) * azn1 * zeta + (p.sigma - 1.0) * xd * azn1 * az)


def friction_force(p: FrictionParams, x: float, xd: float, xdd: float, zeta: float,
                   scale: float = 1.0) -> float:
    """F of eq. (1), its coefficients scaled by the sheath-configuration factor s_c."""
    phi = shape_factor(x, xd, xdd)
    return scale * (p.k_x * phi * x + p.k_zeta * zeta + p.upsilon * xd + p.F_0)
