# The paper's second simulation (§IV, Fig. 3): as sim-1 with sigma_1 = sigma_2 = sigma_3 = 0.1.
/**/tsm_plant:
  ros__parameters:
    period: 0.001
    substeps: 2
/**/tsm_controller:
  ros__parameters:
    kind: adaptive_backstepping
    adaptive_backstepping:
      period: 0.001
      sigma_1: 0.1
      sigma_2: 0.1
      sigma_3: 0.1
tsm_sim:
  ros__parameters:
    feedback: truth
    duration: 60.0
    paper_mse: 5.0782e-5
    description: "paper §IV case 2: sigma_i=0.1, true states at 1 kHz"
