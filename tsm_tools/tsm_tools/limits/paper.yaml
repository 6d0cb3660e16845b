# Tracking limits checked from bags (tests, CI and `tsm-analyze --check`).
# mse_encoder_max: joint-encoder MSE of every run of the scenario must not exceed it [rad²].
# worse_than: {scenario: S, factor: F}: the scenario's MSE is at least F times S's.
experiment:
  mse_encoder_max: 2.2e-4
experiment-varied:
  mse_encoder_max: 3.4e-4
no-compensation:
  worse_than:
    scenario: experiment
    factor: 5.0
no-compensation-same-trajectory:
  worse_than:
    scenario: experiment
    factor: 5.0
