# tsm-tune: study 'tune-pid', best of 80 trials (trial 45):
# worst encoder MSE 2.05829e-05 rad² (its gains unrounded) over 12 configurations of rig-experiment
tsm_controller:
  ros__parameters:
    kind: pid
    pid:
      kp: 9.85267
      ki: 146.361
      kd: 1.93136
