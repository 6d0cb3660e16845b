# Robustness map over the friction (the sheath's friction coefficient mu, as a factor of
# its 0.1: the capstan friction and eq. (1)'s scale both follow it) x the environment
# stiffness k_e (a factor of the paper's 0.4185 N·m/rad), on the rig plant:
#   tsm-sweep sweeps/map-friction-environment.yaml --out results/map-friction-environment --plot docs/figures
scenario: rig-experiment
duration: 20.0
controllers:
  adaptive (paper): {}
  adaptive (tuned): {params: tuned/adaptive.yaml}
  PID (tuned): {params: tuned/pid.yaml}
axes:
  tsm_plant.configuration.mu: {start: 0.25, stop: 4.0, num: 8, log: true, factor: true}
  tsm_plant.environment.k_e: {start: 0.25, stop: 4.0, num: 8, log: true, factor: true}
seeds: [0, 1]
batch: 16
