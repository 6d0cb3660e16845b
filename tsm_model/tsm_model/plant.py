"""The TSM plant as a state vector, its right-hand side and one fixed-step integrator.

Joint dynamics, eq. (2)–(4): m·ÿ + c·ẏ = r_o·(u/r_i − F) − T_e − T_d, with the friction
F of eq. (1) evaluated at the actuator side (rigid tendons: x_i = (r_o/r_i)·y).
Integration is RK4 on fixed sub-steps with u held over each control period (zero-order
hold); the acceleration inside φ comes from the previous sub-step, which breaks the
algebraic loop ẍ_i → F → ÿ.

A new effect adds its states to :data:`STATE`, its terms to :func:`terms` and
:func:`rhs`; the integrator and the loop work on the whole vector.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tsm_model.engine import kernel
from tsm_model.friction import FrictionCoeffs, friction_force, zeta_rate
from tsm_model.sensors import ConfigurationCoeffs, configuration_scale

STATE = ('y', 'yd', 'zeta')          # joint angle [rad], velocity [rad/s], friction state ζ
Y, YD, ZETA = 0, 1, 2
N_STATE = len(STATE)
N_WORK = 5                           # RK4 stages k1..k4 and the stage point


class JointCoeffs(NamedTuple):
    """Joint, pulleys and environment, with the derived constants the right-hand side uses."""

    ratio: float      # r_o / r_i: x_i = ratio·y
    r_i: float
    r_o: float
    inv_m: float      # 1 / m
    c: float
    k_e: float
    A_d: float
    w_d: float        # 2π·f_d


@kernel
def disturbance(p: JointCoeffs, t: float) -> float:
    """T_d = A_d·sin(2π·f_d·t)."""
    return p.A_d * math.sin(p.w_d * t) if p.A_d != 0.0 else 0.0


@kernel
def terms(fr: FrictionCoeffs, p: JointCoeffs, t: float, s, held: float, u: float,
          scale: float) -> tuple[float, float, float, float]:
    """(ÿ, ζ̇, F, T_o) at one point: eq. (1) at the actuator side and eq. (3)."""
    y, yd, zeta = s[Y], s[YD], s[ZETA]
    k = p.ratio
    x, xd = k * y, k * yd
    f = friction_force(fr, x, xd, k * held, zeta, scale)                         # (1)
    t_o = p.r_o * (u / p.r_i - f)                                                # (3)
    ydd = (t_o - p.k_e * y - disturbance(p, t) - p.c * yd) * p.inv_m             # (3)
    return ydd, zeta_rate(fr, zeta, xd), f, t_o                                  # (1)


@kernel
def rhs(fr: FrictionCoeffs, p: JointCoeffs, t: float, s, held: float, u: float,
        scale: float, out) -> None:
    """ṡ into ``out``."""
    ydd, zd, _, _ = terms(fr, p, t, s, held, u, scale)
    out[Y] = s[YD]
    out[YD] = ydd
    out[ZETA] = zd


@kernel
def rk4(fr: FrictionCoeffs, p: JointCoeffs, t: float, h: float, s, held: float, u: float,
        scale: float, work) -> None:
    """One classical RK4 step of length h, in place; ``work`` holds N_WORK vectors."""
    k1, k2, k3, k4, z = work[0], work[1], work[2], work[3], work[4]
    n = len(s)
    rhs(fr, p, t, s, held, u, scale, k1)
    for i in range(n):
        z[i] = s[i] + h / 2 * k1[i]
    rhs(fr, p, t + h / 2, z, held, u, scale, k2)
    for i in range(n):
        z[i] = s[i] + h / 2 * k2[i]
    rhs(fr, p, t + h / 2, z, held, u, scale, k3)
    for i in range(n):
        z[i] = s[i] + h * k3[i]
    rhs(fr, p, t + h, z, held, u, scale, k4)
    for i in range(n):
        s[i] = s[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])


@kernel
def step(fr: FrictionCoeffs, p: JointCoeffs, cfg: ConfigurationCoeffs, tones, s, held: float,
         t0: float, h: float, substeps: int, u: float, work) -> float:
    """Integrate one control period [t0, t0 + substeps·h) with u held; returns the held
    acceleration ÿ at its end. False (NaN) state is the caller's to check."""
    for i in range(substeps):
        t = t0 + i * h
        scale = configuration_scale(cfg, tones, t)
        rk4(fr, p, t, h, s, held, u, scale, work)
        held = terms(fr, p, t + h, s, held, u, scale)[0]
    return held


@kernel
def saturate(u: float, u_max: float) -> float:
    """The actuator's torque limit |u| <= u_max."""
    return max(-u_max, min(u_max, u))
