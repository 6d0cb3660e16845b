"""Control laws: the paper's adaptive backstepping, eq. (6)–(14), and a PID baseline.

Adaptive backstepping (Do et al.):
    ξ_1 = y − y_r                                                   (6)
    ξ_2 = ẏ − ẏ_r + α_1·ξ_1,   ξ̇_1 = ξ_2 − α_1·ξ_1                (7), (8)
    φ   = [x_i·φ(x_i, ẋ_i, ẍ_i), ẋ_i, ẏ]ᵀ                           (5)
    u   = (r_i/r_o)·(m̂·ū − D̂*·tanh(ξ_2/ε))                          (10)
    ū   = ÿ_r − α_1·ξ̇_1 − ξ_1 − α_2·ξ_2 − Θ̂ᵀ·φ                      (11)
    dΘ̂/dt  = k_Θ·ξ_2·φ − σ_1·Θ̂                                      (12)
    dm̂/dt  = −k_m·ξ_2·ū − σ_2·m̂                                     (13)
    dD̂*/dt = k_D·ξ_2·tanh(ξ_2/ε) − σ_3·D̂*                           (14)
in discrete time at the control period T: u_k from the estimates at t_k, then one
forward-Euler step of the adaptive states. Projection, adaptation dead-zone and
saturation awareness are documented in tsm_controller.adaptive_backstepping.

PID: u = K_p·e + K_i·∫e dt + K_d·ė, e = y_r − y, integrator clamped to ±u_max/K_i.

Cascade (beyond the paper; it uses the actuator encoder): an outer PI on the joint sets
the actuator angle, an inner PD on the actuator encoder holds it,
    x_d = (r_o/r_i)·(y_r + k_po·e + k_io·∫e dt),   ẋ_d = (r_o/r_i)·ẏ_r
    u   = k_pa·(x_d − x) + k_da·(ẋ_d − ẋ),
so the tendons' stretch and the sheath's dead band are taken up by the outer loop's
integral and the inner loop works on the stiff actuator side. The integral is clamped to
±x_int_max.

Each law takes its state vector (N_STATE floats, updated in place) and returns
(u, clipped): the command and whether the law itself clipped it to ±u_max.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tsm_model.engine import kernel
from tsm_model.friction import shape_factor

ADAPTIVE_BACKSTEPPING, PID, CASCADE = 0, 1, 2
KINDS = ('adaptive_backstepping', 'pid', 'cascade')
N_STATE = 9
# Adaptive backstepping: Θ̂ (3), m̂, D̂*, and ξ_1, ξ_2, ū and clipped (1.0/0.0) of the
# last update.
THETA, M_HAT, D_HAT, XI_1, XI_2, U_BAR, AB_CLIPPED = 0, 3, 4, 5, 6, 7, 8
AB_DIAGNOSTICS = ('theta_hat_1', 'theta_hat_2', 'theta_hat_3', 'm_hat', 'D_hat', 'xi_1', 'xi_2',
                  'u_bar', 'saturated')
# PID: the last error, the integral, clipped.
ERROR, INTEGRAL, PID_CLIPPED = 0, 1, 2
PID_DIAGNOSTICS = ('error', 'integral', 'saturated')
# Cascade: the joint error, its integral, clipped, the actuator set-point.
X_DEMAND = 3
CASCADE_DIAGNOSTICS = ('error', 'integral', 'saturated', 'x_demand')
DIAGNOSTICS = (AB_DIAGNOSTICS, PID_DIAGNOSTICS, CASCADE_DIAGNOSTICS)


class AdaptiveCoeffs(NamedTuple):
    period: float
    alpha_1: float
    alpha_2: float
    k_theta: float
    k_m: float
    k_D: float
    sigma_1: float
    sigma_2: float
    sigma_3: float
    epsilon: float
    r_i: float
    r_o: float
    projection: bool
    m_min: float
    m_max: float
    D_max: float
    dead_zone: float
    saturation_aware: bool
    u_max: float


class CascadeCoeffs(NamedTuple):
    period: float
    k_po: float
    k_io: float
    k_pa: float
    k_da: float
    ratio: float        # r_o / r_i
    x_int_max: float    # clamp of k_io·∫e [rad]
    u_max: float


class PidCoeffs(NamedTuple):
    period: float
    kp: float
    ki: float
    kd: float
    u_max: float


@kernel
def project_m(p: AdaptiveCoeffs, m_hat: float) -> float:
    """m̂ onto [m_min, m_max] under projection."""
    return min(max(m_hat, p.m_min), p.m_max) if p.projection else m_hat


@kernel
def project_d(p: AdaptiveCoeffs, d_hat: float) -> float:
    """D̂* onto [0, D_max] under projection."""
    return min(max(d_hat, 0.0), p.D_max) if p.projection else d_hat


@kernel
def adaptive_reset(p: AdaptiveCoeffs, s, m_hat_0: float, D_hat_0: float) -> None:
    for i in range(len(s)):
        s[i] = 0.0
    s[M_HAT] = project_m(p, m_hat_0)
    s[D_HAT] = project_d(p, D_hat_0)


@kernel
def adaptive_backstepping(p: AdaptiveCoeffs, s, y_r: float, yd_r: float, ydd_r: float,
                          x: float, xd: float, xdd: float, y: float, yd: float
                          ) -> tuple[float, bool]:
    """u_k from the reference and the actuator (x) and joint (y) estimates at t_k."""
    xi_1 = y - y_r                                                              # (6)
    xi_2 = yd - yd_r + p.alpha_1 * xi_1                                         # (7)
    xi_1_dot = xi_2 - p.alpha_1 * xi_1                                          # (8)
    phi_0, phi_1, phi_2 = x * shape_factor(x, xd, xdd), xd, yd                  # (5)
    th_0, th_1, th_2 = s[THETA], s[THETA + 1], s[THETA + 2]
    u_bar = (ydd_r - p.alpha_1 * xi_1_dot - xi_1 - p.alpha_2 * xi_2
             - (th_0 * phi_0 + th_1 * phi_1 + th_2 * phi_2))                    # (11)
    smooth = math.tanh(xi_2 / p.epsilon)
    u = (p.r_i / p.r_o) * (s[M_HAT] * u_bar - s[D_HAT] * smooth)                # (10)
    clipped = p.saturation_aware and abs(u) > p.u_max
    if clipped:
        u = math.copysign(p.u_max, u)
    dt = p.period
    if abs(xi_2) > p.dead_zone:
        s[THETA] = th_0 + dt * (p.k_theta * xi_2 * phi_0 - p.sigma_1 * th_0)   # (12)
        s[THETA + 1] = th_1 + dt * (p.k_theta * xi_2 * phi_1 - p.sigma_1 * th_1)
        s[THETA + 2] = th_2 + dt * (p.k_theta * xi_2 * phi_2 - p.sigma_1 * th_2)
        if not clipped:
            s[M_HAT] = project_m(p, s[M_HAT] + dt * (-p.k_m * xi_2 * u_bar - p.sigma_2 * s[M_HAT]))  # (13)
            s[D_HAT] = project_d(p, s[D_HAT] + dt * (p.k_D * xi_2 * smooth - p.sigma_3 * s[D_HAT]))  # (14)
    s[XI_1], s[XI_2], s[U_BAR] = xi_1, xi_2, u_bar
    s[AB_CLIPPED] = 1.0 if clipped else 0.0
    return u, clipped


@kernel
def integrate(s, e: float, period: float, gain: float, bound: float) -> None:
    """ERROR := e, INTEGRAL += e·T, clamped so that gain·INTEGRAL stays within ±bound."""
    s[INTEGRAL] += e * period
    if gain > 0.0:
        limit = bound / gain
        s[INTEGRAL] = max(-limit, min(limit, s[INTEGRAL]))
    s[ERROR] = e


@kernel
def pid_reset(s) -> None:
    for i in range(len(s)):
        s[i] = 0.0


@kernel
def pid(p: PidCoeffs, s, y_r: float, yd_r: float, y: float, yd: float) -> tuple[float, bool]:
    """u_k from the reference and the joint estimate at t_k."""
    e = y_r - y
    de = yd_r - yd
    integrate(s, e, p.period, p.ki, p.u_max)
    u = p.kp * e + p.ki * s[INTEGRAL] + p.kd * de
    clipped = abs(u) > p.u_max
    s[PID_CLIPPED] = 1.0 if clipped else 0.0
    return max(-p.u_max, min(p.u_max, u)), clipped


@kernel
def cascade(p: CascadeCoeffs, s, y_r: float, yd_r: float, x: float, xd: float, y: float
            ) -> tuple[float, bool]:
    """u_k from the reference, the actuator (x) and the joint (y) estimates at t_k."""
    e = y_r - y
    integrate(s, e, p.period, p.k_io, p.x_int_max)
    x_d = p.ratio * (y_r + p.k_po * e + p.k_io * s[INTEGRAL])
    s[X_DEMAND] = x_d
    u = p.k_pa * (x_d - x) + p.k_da * (p.ratio * yd_r - xd)
    clipped = abs(u) > p.u_max
    s[PID_CLIPPED] = 1.0 if clipped else 0.0
    return max(-p.u_max, min(p.u_max, u)), clipped
