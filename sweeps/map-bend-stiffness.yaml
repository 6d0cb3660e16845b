# Robustness map over the sheath's bend angle x the tendon stiffness, on the rig plant,
# both axes beyond their documented ranges (pi/2-3pi rad, 1000-6000 N/m; docs/design.md §7):
#   tsm-sweep sweeps/map-bend-stiffness.yaml --out results/map-bend-stiffness --plot docs/figures
scenario: rig-experiment
duration: 20.0
controllers:
  adaptive (paper): {}
  adaptive (tuned): {params: tuned/adaptive.yaml}
  PID (tuned): {params: tuned/pid.yaml}
axes:
  tsm_plant.configuration.theta_0: {start: 1.0, stop: 12.0, num: 8, log: true}
  tsm_plant.tendon.stiffness: {start: 500.0, stop: 12000.0, num: 8, log: true}
seeds: [0, 1]
batch: 16
