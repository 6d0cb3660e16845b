# The paper's third simulation (§IV, Fig. 4): as sim-1 with the smaller gains.
/**/tsm_plant:
  ros__parameters:
    period: 0.001
    substeps: 2
/**/tsm_controller:
  ros__parameters:
    kind: adaptive_backstepping
    adaptive_backstepping:
      period: 0.001
      alpha_1: 3.0
      alpha_2: 8.0
      k_theta: 0.25
      k_m: 0.25
      k_D: 0.5
tsm_sim:
  ros__parameters:
    feedback: truth
    duration: 60.0
    paper_mse: 9.4264e-5
    description: "paper §IV case 3: alpha_1=3, alpha_2=8, k=0.25/0.25/0.5, true states at 1 kHz"
