"""Offline simulator: the whole loop in one process, no ROS.

One step k, the same order the node graph uses:
plant samples at t_k → estimators update → controller computes u_k → plant integrates
[t_k, t_k + T) with u_k held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tsm_controller.base import Feedback
from tsm_controller.config import make_controller
from tsm_controller.reference import Reference
from tsm_estimator.config import make_estimator
from tsm_estimator.velocity_estimator import Estimate
from tsm_plant.plant import TsmPlant
from tsm_tools.analysis import mse
from tsm_tools.scenarios import Scenario

COLUMNS = ('t', 'y_r', 'yd_r', 'y_enc', 'x_enc', 'y', 'yd', 'x', 'xd', 'zeta', 'scale',
           'yd_hat', 'xd_hat', 'u', 'u_applied')


@dataclass
class SimResult:
    scenario: str
    duration_s: float
    seed: int
    data: dict[str, np.ndarray]
    diagnostics: dict[str, np.ndarray]
    saturations: int

    @property
    def mse_encoder(self) -> float:
        return mse(self.data['y_enc'], self.data['y_r'])

    @property
    def mse_truth(self) -> float:
        return mse(self.data['y'], self.data['y_r'])

    def summary(self) -> dict[str, float | int | str]:
        return {'scenario': self.scenario, 'duration_s': self.duration_s, 'seed': self.seed,
                'samples': int(self.data['t'].size), 'mse_encoder': self.mse_encoder,
                'mse_truth': self.mse_truth, 'saturations': self.saturations}


def simulate(scenario: Scenario, *, duration: float | None = None) -> SimResult:
    """Run ``scenario`` for ``duration`` seconds (default: the scenario's)."""
    duration = scenario.sim.duration if duration is None else duration
    plant = TsmPlant(scenario.plant)
    controller = make_controller(scenario.controller)
    reference = Reference(scenario.controller.reference)
    joint_est, actuator_est = make_estimator(scenario.estimator), make_estimator(scenario.estimator)
    truth_feedback = scenario.sim.feedback == 'truth'
    n = int(round(duration / scenario.plant.period))
    rows = np.empty((n, len(COLUMNS)))
    diag: dict[str, list[float]] = {}
    for k in range(n):
        meas, tr = plant.measure(), plant.truth()
        ref = reference.sample(tr.t)
        if truth_feedback:
            fb = Feedback(joint=Estimate(tr.y, tr.yd, tr.ydd), actuator=Estimate(tr.x, tr.xd, tr.xdd))
        else:
            fb = Feedback(joint=joint_est.update(meas.joint), actuator=actuator_est.update(meas.actuator))
        u = controller.update(ref, fb)
        for key, value in controller.diagnostics().items():
            diag.setdefault(key, []).append(value)
        rows[k] = (tr.t, ref.position, ref.velocity, meas.joint, meas.actuator, tr.y, tr.yd, tr.x,
                   tr.xd, tr.zeta, tr.scale, fb.joint.velocity, fb.actuator.velocity, u,
                   plant.saturate(u))
        plant.step(u)
    data = {c: rows[:, i] for i, c in enumerate(COLUMNS)}
    return SimResult(scenario=scenario.name, duration_s=n * scenario.plant.period,
                     seed=scenario.plant.seed, data=data,
                     diagnostics={k: np.asarray(v) for k, v in diag.items()},
                     saturations=plant.saturations)
