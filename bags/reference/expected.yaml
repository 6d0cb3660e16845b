# MSE of each reference bag as tsm-launch printed it when the bag was recorded.
# Recorded with: tsm-launch --scenario S --seed N --duration 5 --bag bags/reference/S-sN
# The analysis of the committed bag must give these numbers exactly (tests/test_analysis.py).
experiment-s1:
  scenario: experiment
  seed: 1
  samples: 500
  mse_encoder: 0.00010947829737323912
  mse_truth: 0.0001092262293209808
experiment-varied-s2:
  scenario: experiment-varied
  seed: 2
  samples: 500
  mse_encoder: 0.0001094776737922796
  mse_truth: 0.00010979349384406401
no-compensation-s1:
  scenario: no-compensation
  seed: 1
  samples: 500
  mse_encoder: 0.000739004901654674
  mse_truth: 0.0007414898912379537
