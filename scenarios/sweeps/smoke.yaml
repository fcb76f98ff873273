name: smoke
description: A small sweep (CI-sized) of the Fig. 2 circle, 12 s
base: ../peaking/circle-full.yaml
modes: [sampled, mujoco]
grid:
  controller.k1: [0.2, 0.3]
  duration: [12.0]
seeds: [1, 2]
