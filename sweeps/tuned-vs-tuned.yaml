# The tuned gains against the untuned ones, on the configurations they were tuned on
# (tune-pid.yaml, tune-adaptive.yaml):
#   tsm-sweep sweeps/tuned-vs-tuned.yaml --out results/tuned-vs-tuned --report
scenario: rig-experiment
duration: 20.0
controllers:
  adaptive (paper): {}
  adaptive (tuned): {params: tuned/adaptive.yaml}
  PID (nominal-tuned): {kind: pid, pid.kp: 8.0, pid.ki: 128.0, pid.kd: 1.345}
  PID (tuned): {params: tuned/pid.yaml}
axes:
  tsm_plant.configuration.theta_0: [1.5708, 3.1416, 6.2832, 9.4248]
  tsm_plant.tendon.stiffness: [1000.0, 2800.0, 6000.0]
seeds: [0]
batch: 12
