# tsm-tune: study 'tune-adaptive', best of 80 trials (trial 65):
# worst encoder MSE 0.000317484 rad² over 12 configurations of rig-experiment
tsm_controller:
  ros__parameters:
    kind: adaptive_backstepping
    adaptive_backstepping:
      alpha_1: 23.25115552150125
      alpha_2: 6.829369798373098
      k_theta: 0.01286128242368425
      k_m: 0.0068560497565808955
      k_D: 0.0834123482073033
