# tsm-tune: study 'tune-adaptive', best of 80 trials (trial 65):
# worst encoder MSE 0.000317484 rad² (its gains unrounded) over 12 configurations of rig-experiment
tsm_controller:
  ros__parameters:
    kind: adaptive_backstepping
    adaptive_backstepping:
      alpha_1: 23.2512
      alpha_2: 6.82937
      k_theta: 0.0128613
      k_m: 0.00685605
      k_D: 0.0834123
