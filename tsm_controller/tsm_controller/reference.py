"""Reference trajectories y_r(t) with the derivatives the backstepping law needs."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tsm_msgs_py.params import ParameterError, ParamGroup, spec


@dataclass(frozen=True)
class ReferenceSample:
    position: float
    velocity: float
    acceleration: float


@dataclass(frozen=True)
class ReferenceParams(ParamGroup):
    """Default: the paper's y_r = 0.4·sin(0.4π·t)."""

    kind: str = spec('sine', choices=('sine', 'multisine', 'step'), doc='reference shape')
    amplitude: float = spec(0.4, low=0.0, high=3.2, doc='sine amplitude, multi-sine total amplitude or step height [rad]')
    frequency: float = spec(0.2, low=0.0, low_open=True, high=10.0, doc='sine frequency; multi-sine base frequency; step repetition frequency [Hz]')
    rise_time: float = spec(1.0, low=0.0, low_open=True, doc='smoothed-step transition time [s]')

    def check(self) -> None:
        if self.kind == 'step' and self.rise_time > 0.5 / self.frequency:
            raise ParameterError(f'parameter rise_time = {self.rise_time!r} is invalid: must be '
                                 f'<= half the step period ({0.5 / self.frequency:g} s)')


def sine(amplitude: float, frequency: float, t: float) -> ReferenceSample:
    w = 2 * math.pi * frequency
    s, c = math.sin(w * t), math.cos(w * t)
    return ReferenceSample(amplitude * s, amplitude * w * c, -amplitude * w * w * s)


_MULTISINE = ((1.0, 1.0, 0.0), (2.5, 0.5, 1.0), (4.0, 0.3, 2.0))  # (freq ratio, weight, phase)


def smooth_step(height: float, rise: float, t: float) -> ReferenceSample:
    """Quintic (minimum-jerk) transition from 0 to ``height`` over [0, rise]."""
    if t <= 0.0:
        return ReferenceSample(0.0, 0.0, 0.0)
    if t >= rise:
        return ReferenceSample(height, 0.0, 0.0)
    s = t / rise
    pos = height * (10 * s**3 - 15 * s**4 + 6 * s**5)
    vel = height * (30 * s**2 - 60 * s**3 + 30 * s**4) / rise
    acc = height * (60 * s - 180 * s**2 + 120 * s**3) / rise**2
    return ReferenceSample(pos, vel, acc)


class Reference:
    """Sine, multi-sine (three incommensurate tones) or a periodic smoothed step."""

    def __init__(self, params: ReferenceParams | None = None) -> None:
        self.params = params or ReferenceParams()

    def sample(self, t: float) -> ReferenceSample:
        p = self.params
        if p.kind == 'sine':
            return sine(p.amplitude, p.frequency, t)
        if p.kind == 'multisine':
            total = sum(w for _, w, _ in _MULTISINE)
            pos = vel = acc = 0.0
            for ratio, weight, phase in _MULTISINE:
                f = p.frequency * ratio
                w = 2 * math.pi * f
                a = p.amplitude * weight / total
                pos += a * math.sin(w * t + phase) - a * math.sin(phase)
                vel += a * w * math.cos(w * t + phase)
                acc -= a * w * w * math.sin(w * t + phase)
            return ReferenceSample(pos, vel, acc)
        # Periodic step: up for half a period, down for the other half.
        period = 1.0 / p.frequency
        tau = t % period
        half = 0.5 * period
        if tau < half:
            return smooth_step(p.amplitude, p.rise_time, tau)
        down = smooth_step(p.amplitude, p.rise_time, tau - half)
        return ReferenceSample(p.amplitude - down.position, -down.velocity, -down.acceleration)
