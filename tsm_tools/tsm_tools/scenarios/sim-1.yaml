# The paper's first simulation (§IV, Fig. 2): §IV gains, controller at 1 kHz on true states,
# sinusoidal disturbance T_d = 0.2·sin(0.2π·t).
/**/tsm_plant:
  ros__parameters:
    period: 0.001
    substeps: 2
/**/tsm_controller:
  ros__parameters:
    kind: adaptive_backstepping
    adaptive_backstepping:
      period: 0.001
tsm_sim:
  ros__parameters:
    feedback: truth
    duration: 60.0
    paper_mse: 4.3855e-6
    description: "paper §IV case 1: alpha_1=10, alpha_2=15, sigma_i=0.01, true states at 1 kHz"
