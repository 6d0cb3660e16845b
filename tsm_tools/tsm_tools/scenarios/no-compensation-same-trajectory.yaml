# The paper's "without any compensation" PID (§V) on the trajectory of `experiment`
# (y_r = 0.4·sin(0.4πt)): the same-trajectory baseline, so that the two compare sample
# for sample. `no-compensation` is the paper's own Fig. 7 trajectory (0.3 rad).
# Moderate hand-tuned gains; a high-gain PID does much better on this plant (README).
/**/tsm_plant:
  ros__parameters:
    environment:
      A_d: 0.0
/**/tsm_estimator:
  ros__parameters:
    kind: tilli
/**/tsm_controller:
  ros__parameters:
    kind: pid
    pid:
      kp: 2.0
      ki: 2.0
      kd: 0.05
tsm_sim:
  ros__parameters:
    feedback: sensors
    duration: 20.0
    description: "no compensation on the experiment's trajectory (0.4 rad): PID on the joint encoder at 100 Hz"
