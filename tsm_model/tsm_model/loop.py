"""One closed-loop trial, in the order the node graph runs it.

Each sample k: the plant is sampled at t_k (encoders, truth) → the estimators update →
the controller computes u_k → the plant integrates [t_k, t_k + T) with u_k held.
:func:`trial` does it for n samples and returns the metrics; given a series array it
also writes one row of :data:`COLUMNS` (and the controller's state) per sample.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tsm_model import controllers, estimators, plant, reference, sensors
from tsm_model.engine import kernel
from tsm_model.friction import FrictionCoeffs
from tsm_model.plant import YD, ZETA, Y, JointCoeffs, RigCoeffs
from tsm_model.sensors import ConfigurationCoeffs

COLUMNS = ('t', 'y_r', 'yd_r', 'y_enc', 'x_enc', 'y', 'yd', 'x', 'xd', 'zeta', 'scale',
           'yd_hat', 'xd_hat', 'u', 'u_applied')
N_COLUMNS = len(COLUMNS) + controllers.N_STATE      # then the controller's state vector
METRICS = ('status', 'samples', 'sum_e2_encoder', 'sum_e2_truth', 'max_abs_e_encoder',
           'max_abs_e_truth', 'sum_u2', 'saturated_controller', 'saturated_plant')
OK, UNSTABLE, BAD_COMMAND = 0, 1, 2
STATUS = ('ok', 'unstable', 'non-finite command')


class EncoderCoeffs(NamedTuple):
    resolution: float
    phase_actuator: float
    zero_actuator: int
    phase_joint: float
    zero_joint: int


class PlantCoeffs(NamedTuple):
    friction: FrictionCoeffs
    joint: JointCoeffs
    rig: RigCoeffs
    configuration: ConfigurationCoeffs
    encoders: EncoderCoeffs
    u_max: float
    substeps: int
    h: float          # T / substeps


class LoopCoeffs(NamedTuple):
    period_ns: int
    truth_feedback: bool
    estimator_kind: int
    estimator: estimators.EstimatorCoeffs
    controller_kind: int
    adaptive: controllers.AdaptiveCoeffs
    pid: controllers.PidCoeffs
    cascade: controllers.CascadeCoeffs
    m_hat_0: float
    D_hat_0: float
    reference: reference.ReferenceCoeffs


@kernel
def trial(n: int, pc: PlantCoeffs, lc: LoopCoeffs, tones, s, work, est_a, est_j, ctl, series):
    """Run n samples from plant state ``s`` (held acceleration 0); returns METRICS.

    ``series``: an array of n rows of N_COLUMNS, or of no rows for metrics only.
    """
    fr, jp, rc, cfg, enc = pc.friction, pc.joint, pc.rig, pc.configuration, pc.encoders
    h = pc.h
    estimators.reset(lc.estimator_kind, est_a, 0.0)
    estimators.reset(lc.estimator_kind, est_j, 0.0)
    if lc.controller_kind == controllers.ADAPTIVE_BACKSTEPPING:
        controllers.adaptive_reset(lc.adaptive, ctl, lc.m_hat_0, lc.D_hat_0)
    else:
        controllers.pid_reset(ctl)
    record = len(series) > 0
    held = 0.0
    status, done = OK, 0
    sum_e2_enc = sum_e2 = max_e_enc = max_e = sum_u2 = 0.0
    sat_ctl = sat_plant = 0
    for k in range(n):
        t = (k * lc.period_ns) / 1e9
        y, yd, zeta = s[Y], s[YD], s[ZETA]
        x, xd, xdd = plant.actuator(jp, rc, s, held)
        x_enc = sensors.encoder_count(x, enc.phase_actuator, enc.resolution,
                                      enc.zero_actuator) * enc.resolution
        y_enc = sensors.encoder_count(y, enc.phase_joint, enc.resolution, enc.zero_joint) * enc.resolution
        y_r, yd_r, ydd_r = reference.sample(lc.reference, t)
        if lc.truth_feedback:
            xa, xda, xdda = x, xd, xdd
            yj, ydj = y, yd
        else:
            xa, xda, xdda = estimators.update(lc.estimator_kind, lc.estimator, est_a, x_enc)
            yj, ydj, _ = estimators.update(lc.estimator_kind, lc.estimator, est_j, y_enc)
        if lc.controller_kind == controllers.ADAPTIVE_BACKSTEPPING:
            u, clipped = controllers.adaptive_backstepping(lc.adaptive, ctl, y_r, yd_r, ydd_r,
                                                           xa, xda, xdda, yj, ydj)
        elif lc.controller_kind == controllers.PID:
            u, clipped = controllers.pid(lc.pid, ctl, y_r, yd_r, yj, ydj)
        elif lc.controller_kind == controllers.CASCADE:
            u, clipped = controllers.cascade(lc.cascade, ctl, y_r, yd_r, xa, xda, yj)
        else:   # a kind with no branch here must never run as another
            raise ValueError('loop.trial: unknown controller kind')
        applied = plant.saturate(u, pc.u_max)
        if record:
            row = series[k]
            row[0], row[1], row[2], row[3], row[4] = t, y_r, yd_r, y_enc, x_enc
            row[5], row[6], row[7], row[8], row[9] = y, yd, x, xd, zeta
            row[10] = sensors.configuration_scale(cfg, tones, t)
            row[11], row[12], row[13], row[14] = ydj, xda, u, applied
            for i in range(len(ctl)):
                row[15 + i] = ctl[i]
        e_enc, e = y_enc - y_r, y - y_r
        sum_e2_enc += e_enc * e_enc
        sum_e2 += e * e
        max_e_enc = max(max_e_enc, abs(e_enc))
        max_e = max(max_e, abs(e))
        done = k + 1
        if not math.isfinite(u):
            status = BAD_COMMAND
            break
        if clipped:
            sat_ctl += 1
        if applied != u:
            sat_plant += 1
        sum_u2 += applied * applied
        held = plant.step(fr, jp, rc, cfg, tones, s, held, t, h, pc.substeps, applied, work)
        finite = math.isfinite(held)
        for i in range(len(s)):
            finite = finite and math.isfinite(s[i])
        if not finite:
            status = UNSTABLE
            break
    return status, done, sum_e2_enc, sum_e2, max_e_enc, max_e, sum_u2, sat_ctl, sat_plant
