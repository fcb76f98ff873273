name: onset-k1-rate
description: Peaking onset against k1 and the control rate, paper Fig. 2 circle, full setting
base: ../peaking/circle-full.yaml
modes: [sampled, mujoco]
grid:
  controller.k1: [0.1, 0.15, 0.2, 0.3, 0.4]
  control_rate: [25.0, 50.0, 100.0, 250.0]
seeds: 10
