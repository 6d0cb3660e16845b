# Tune the PID on the rig plant for the worst case over bend angle x tendon stiffness
# (their documented ranges, docs/design.md §7):
#   tsm-tune sweeps/tune-pid.yaml --params sweeps/tuned/pid.yaml
scenario: rig-experiment
duration: 20.0
controller: {kind: pid}
gains:
  pid.kp: {low: 0.5, high: 64.0, log: true}
  pid.ki: {low: 1.0, high: 1024.0, log: true}
  pid.kd: {low: 0.01, high: 8.0, log: true}
configurations:
  axes:
    tsm_plant.configuration.theta_0: [1.5708, 3.1416, 6.2832, 9.4248]
    tsm_plant.tendon.stiffness: [1000.0, 2800.0, 6000.0]
  seeds: [0]
objective: worst
max_clipped: 0.01
trials: 80
seed: 0
