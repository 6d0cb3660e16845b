"""The TSM plant: motor torque → tendon-sheath pair → distal joint → elastic environment.

Joint dynamics, eq. (2)–(4): m·ÿ + c·ẏ = r_o·(u/r_i − F) − T_e − T_d, with the friction
F of eq. (1) evaluated at the actuator side (rigid tendons: x_i = (r_o/r_i)·y).
Integration is RK4 on fixed sub-steps with u held over each control period (zero-order
hold); the acceleration inside φ comes from the previous sub-step, which breaks the
algebraic loop ẍ_i → F → ÿ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tsm_msgs_py.contract import sample_ns
from tsm_msgs_py.params import ParamGroup, spec
from tsm_plant.configuration import ConfigurationParams, SheathConfiguration
from tsm_plant.friction import FrictionParams
from tsm_plant.sensors import Encoder, Loadcells, SensorParams


class PlantFault(RuntimeError):
    """The integrated state became non-finite."""


@dataclass(frozen=True)
class JointParams(ParamGroup):
    m: float = spec(0.0349, low=0.0, low_open=True, doc='joint rotational inertia m [kg·m²]')
    c: float = spec(0.0105, low=0.0, doc='joint damping c [N·m·s/rad]')
    r_i: float = spec(0.025, low=0.0, low_open=True, doc='actuator pulley radius r_i [m]')
    r_o: float = spec(0.025, low=0.0, low_open=True, doc='joint pulley radius r_o [m]')


@dataclass(frozen=True)
class EnvironmentParams(ParamGroup):
    k_e: float = spec(0.4185, low=0.0, doc='elastic environment stiffness k_e [N·m/rad]')
    A_d: float = spec(0.2, low=0.0, doc='sinusoidal disturbance amplitude A_d [N·m]')
    f_d: float = spec(0.1, low=0.0, doc='sinusoidal disturbance frequency f_d [Hz]')


@dataclass(frozen=True)
class PlantParams(ParamGroup):
    """Everything the plant needs; defaults are the paper's §IV values."""

    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='control period T [s]', read_only=True)
    substeps: int = spec(10, low=1, high=10000, doc='RK4 sub-steps per control period', read_only=True)
    u_max: float = spec(1.0, low=0.0, low_open=True, doc='actuator torque limit |u| <= u_max [N·m]')
    seed: int = spec(0, low=0, high=2**31 - 1, doc='seed of the configuration path and the sensor noise', read_only=True)
    friction: FrictionParams = field(default_factory=FrictionParams)
    joint: JointParams = field(default_factory=JointParams)
    environment: EnvironmentParams = field(default_factory=EnvironmentParams)
    configuration: ConfigurationParams = field(default_factory=ConfigurationParams)
    sensors: SensorParams = field(default_factory=SensorParams)


@dataclass(frozen=True)
class Truth:
    """Ground truth at t_k (state before u_k acts; torques over the period ending at t_k)."""

    t: float
    y: float
    yd: float
    ydd: float
    x: float
    xd: float
    xdd: float
    zeta: float
    friction: float
    distal_torque: float
    environment_torque: float
    disturbance_torque: float
    scale: float
    applied_torque: float


@dataclass(frozen=True)
class Measurement:
    """What the sensors give at t_k."""

    t: float
    actuator: float
    joint: float
    tension_1: float
    tension_2: float


class TsmPlant:
    """Fixed-step simulation of the TSM-driven joint, sampled every ``period``."""

    def __init__(self, params: PlantParams | None = None) -> None:
        self.params = params or PlantParams()
        config_rng, noise_rng, phase_rng = np.random.default_rng(self.params.seed).spawn(3)
        self.configuration = SheathConfiguration(self.params.configuration, rng=config_rng)
        self.actuator_encoder = Encoder(self.params.sensors, rng=phase_rng)
        self.joint_encoder = Encoder(self.params.sensors, rng=phase_rng)
        self.loadcells = Loadcells(self.params.sensors, r_i=self.params.joint.r_i, rng=noise_rng)
        self.step_index = 0
        self.saturations = 0
        # State: joint angle, velocity, friction internal state; held acceleration.
        self._y = self._yd = self._zeta = self._ydd = 0.0
        self._u = 0.0
        self._h = self.params.period / self.params.substeps
        self._ratio = self.params.joint.r_o / self.params.joint.r_i
        self._terms = self._make_rhs()

    def reconfigure(self, params: PlantParams) -> None:
        """New friction, joint, environment or torque-limit values; state and time kept."""
        fixed = ('period', 'substeps', 'seed', 'sensors', 'configuration')
        changed = [k for k in fixed if getattr(params, k) != getattr(self.params, k)]
        if changed:
            raise ValueError(f'cannot change {changed[0]} of a running plant')
        self.params = params
        self._ratio = params.joint.r_o / params.joint.r_i
        self.loadcells.r_i = params.joint.r_i
        self._terms = self._make_rhs()

    def set_state(self, *, y: float = 0.0, yd: float = 0.0, zeta: float = 0.0) -> None:
        """Start from a given joint angle, velocity and friction state (default: all zero)."""
        self._y, self._yd, self._zeta, self._ydd = float(y), float(yd), float(zeta), 0.0

    @property
    def t(self) -> float:
        """Sim time t_k of the current sample, from integer nanoseconds (as the stamps are)."""
        return sample_ns(self.step_index, self.params.period) / 1e9

    @property
    def state(self) -> tuple[float, float, float]:
        return self._y, self._yd, self._zeta

    def disturbance(self, t: float) -> float:
        env = self.params.environment
        return env.A_d * math.sin(2.0 * math.pi * env.f_d * t)

    def _make_rhs(self):
        """(ÿ, ζ̇, F, T_o) at one point: eq. (1) and eq. (3), inlined for speed.

        Equal to :func:`friction_force` / :func:`zeta_rate` (a test holds them together).
        """
        p, fr = self.params, self.params.friction
        k, r_o, r_i = self._ratio, p.joint.r_o, p.joint.r_i
        k_x, k_z, ups, f0 = fr.k_x, fr.k_zeta, fr.upsilon, fr.F_0
        rho, sig, n1 = fr.rho, fr.sigma, fr.n - 1.0
        k_e, c, inv_m = p.environment.k_e, p.joint.c, 1.0 / p.joint.m
        a_d, w_d = p.environment.A_d, 2.0 * math.pi * p.environment.f_d
        tanh, sin = math.tanh, math.sin

        def rhs(t: float, y: float, yd: float, zeta: float, ydd_held: float, u: float,
                scale: float) -> tuple[float, float, float, float]:
            x, xd = k * y, k * yd
            s = 0.5 * (1.0 + tanh(xd))
            phi = s + tanh(x) * tanh(k * ydd_held) * (1.0 - s)                     # (1)
            f = scale * (k_x * phi * x + k_z * zeta + ups * xd + f0)               # (1)
            t_o = r_o * (u / r_i - f)                                              # (3)
            t_d = a_d * sin(w_d * t) if a_d else 0.0
            ydd = (t_o - k_e * y - t_d - c * yd) * inv_m                           # (3)
            az = abs(zeta)
            azn1 = az ** n1
            zd = rho * (xd - sig * abs(xd) * azn1 * zeta + (sig - 1.0) * xd * azn1 * az)  # (1)
            return ydd, zd, f, t_o

        return rhs

    def saturate(self, u: float) -> float:
        u_max = self.params.u_max
        return max(-u_max, min(u_max, u))

    def step(self, u: float) -> None:
        """Apply torque ``u`` (saturated to ±u_max) over one period [t_k, t_k + T)."""
        if not math.isfinite(u):
            raise PlantFault(f'non-finite torque command {u!r}')
        applied = self.saturate(u)
        if applied != u:
            self.saturations += 1
        self._u = applied
        h, t0, f = self._h, self.t, self._terms
        y, yd, z, a = self._y, self._yd, self._zeta, self._ydd
        for i in range(self.params.substeps):
            t = t0 + i * h
            s = self.configuration.scale(t)
            k1a, k1z, _, _ = f(t, y, yd, z, a, applied, s)
            k2a, k2z, _, _ = f(t + h / 2, y + h / 2 * yd, yd + h / 2 * k1a, z + h / 2 * k1z, a, applied, s)
            yd2, yd3 = yd + h / 2 * k1a, yd + h / 2 * k2a
            k3a, k3z, _, _ = f(t + h / 2, y + h / 2 * yd2, yd3, z + h / 2 * k2z, a, applied, s)
            yd4 = yd + h * k3a
            k4a, k4z, _, _ = f(t + h, y + h * yd3, yd4, z + h * k3z, a, applied, s)
            y += h / 6 * (yd + 2 * yd2 + 2 * yd3 + yd4)
            yd += h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
            z += h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z)
            a = f(t + h, y, yd, z, a, applied, s)[0]
        if not all(math.isfinite(v) for v in (y, yd, z, a)):
            raise PlantFault(f'plant state became non-finite at t = {t0 + self.params.period:.3f} s')
        self._y, self._yd, self._zeta, self._ydd = y, yd, z, a
        self.step_index += 1

    def truth(self) -> Truth:
        """Ground truth at the current sample t_k."""
        t = self.t
        s = self.configuration.scale(t)
        ydd, _, f, t_o = self._terms(t, self._y, self._yd, self._zeta, self._ydd, self._u, s)
        k = self._ratio
        return Truth(t=t, y=self._y, yd=self._yd, ydd=self._ydd, x=k * self._y, xd=k * self._yd,
                     xdd=k * self._ydd, zeta=self._zeta, friction=f, distal_torque=t_o,
                     environment_torque=self.params.environment.k_e * self._y,
                     disturbance_torque=self.disturbance(t), scale=s, applied_torque=self._u)

    def measure(self) -> Measurement:
        """Encoder and loadcell readings at the current sample t_k."""
        t1, t2 = self.loadcells.read(self._u)
        return Measurement(t=self.t, actuator=self.actuator_encoder.read(self._ratio * self._y),
                           joint=self.joint_encoder.read(self._y), tension_1=t1, tension_2=t2)
