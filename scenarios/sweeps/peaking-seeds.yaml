name: peaking-seeds
description: Peaking onset over 200 noise seeds, paper Fig. 2 circle, full setting (mujoco, 1 mm / 1 mrad noise, 10 ms latency)
base: ../peaking/circle-full.yaml
modes: [mujoco]
seeds: 200
