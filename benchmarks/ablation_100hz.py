"""Why the paper's §IV gains fail at 100 Hz, and what each fix of `experiment` buys.

    .venv/bin/python benchmarks/ablation_100hz.py

Runs 20 s (or --duration) of the `experiment` scenario with the controller settings below and prints
the joint-encoder MSE, the number of saturated commands, and the final m̂ and D̂*.
"""

from __future__ import annotations

import dataclasses

from tsm_controller.config import ControllerConfig
from tsm_msgs_py.params import build
from tsm_tools.scenarios import load
from tsm_tools.simulator import simulate

FROZEN = {'k_m': 0.0, 'sigma_2': 0.0, 'k_D': 0.0, 'k_theta': 0.0}
FIX = {'projection': True, 'm_min': 0.01, 'm_max': 0.08, 'D_max': 0.3}
CASES = [
    ("paper gains (§IV), no additions", {}, 'sensors'),
    ("paper gains, controller on true states at 100 Hz", {}, 'truth'),
    ("no adaptation, m_hat fixed at 0.08", {**FROZEN, 'm_hat_0': 0.08}, 'sensors'),
    ("no adaptation, m_hat fixed at 0.10", {**FROZEN, 'm_hat_0': 0.10}, 'sensors'),
    ("no adaptation, m_hat fixed at 0.15", {**FROZEN, 'm_hat_0': 0.15}, 'sensors'),
    ("projection only (eps = 0.05)", FIX, 'sensors'),
    ("projection + eps = 0.5", {**FIX, 'epsilon': 0.5}, 'sensors'),
    ("projection + eps = 0.5 + saturation-aware (= experiment)",
     {**FIX, 'epsilon': 0.5, 'saturation_aware': True}, 'sensors'),
    ("as experiment, but D_max = 0.5", {**FIX, 'D_max': 0.5, 'epsilon': 0.5, 'saturation_aware': True}, 'sensors'),
]


def main() -> int:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=20.0)
    args = ap.parse_args()
    base = load('experiment')
    print(f"{'case':58s} {'MSE [rad²]':>11s} {'saturated':>9s} {'m_hat':>8s} {'D_hat':>7s}")
    for label, gains, feedback in CASES:
        cfg = build(ControllerConfig, {'adaptive_backstepping': gains})
        s = dataclasses.replace(base, controller=cfg, sim=dataclasses.replace(base.sim, feedback=feedback))
        try:
            r = simulate(s, duration=args.duration)
        except Exception as exc:  # a diverging case is a result here, not an error
            print(f'{label:58s} diverged: {exc}')
            continue
        d = r.diagnostics
        print(f"{label:58s} {r.mse_encoder:11.3e} {r.saturations:9d} {d['m_hat'][-1]:8.4f} {d['D_hat'][-1]:7.3f}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
