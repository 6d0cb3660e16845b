# The paper's "without any compensation" experiment (§V, Fig. 7: y_r = 0.3·sin(0.4πt)):
# a PID on the joint encoder through the same 100 Hz sensor chain, no friction or
# environment model. Moderate hand-tuned gains; a high-gain PID does much better on this
# plant (README). `no-compensation-same-trajectory` is the same PID on the experiment's 0.4 rad.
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
    reference:
      amplitude: 0.3
    pid:
      kp: 2.0
      ki: 2.0
      kd: 0.05
tsm_sim:
  ros__parameters:
    feedback: sensors
    duration: 20.0
    paper_mse: 2.2e-3
    description: "paper §V, no compensation (Fig. 7, 0.3 rad): PID on the joint encoder at 100 Hz"
