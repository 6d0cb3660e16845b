# Tune the paper's adaptive law (the rig-experiment settings: physics bounds) on the same
# configurations as tune-pid.yaml, for the worst case:
#   tsm-tune sweeps/tune-adaptive.yaml --params sweeps/tuned/adaptive.yaml
scenario: rig-experiment
duration: 20.0
controller: {kind: adaptive_backstepping}
gains:
  adaptive_backstepping.alpha_1: {low: 2.0, high: 60.0, log: true}
  adaptive_backstepping.alpha_2: {low: 2.0, high: 60.0, log: true}
  adaptive_backstepping.k_theta: {low: 0.01, high: 5.0, log: true}
  adaptive_backstepping.k_m: {low: 0.005, high: 5.0, log: true}
  adaptive_backstepping.k_D: {low: 0.01, high: 10.0, log: true}
configurations:
  axes:
    tsm_plant.configuration.theta_0: [1.5708, 3.1416, 6.2832, 9.4248]
    tsm_plant.tendon.stiffness: [1000.0, 2800.0, 6000.0]
  seeds: [0]
objective: worst
max_clipped: 0.01
trials: 80
seed: 0
