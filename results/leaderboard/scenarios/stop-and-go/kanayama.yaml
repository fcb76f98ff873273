name: bench-stop-and-go-kanayama
description: Leaderboard, stop-and-go (line, stop, arc, turn in place, backward line,
  then hold from 28 s), with Kanayama's tracking law
duration: 40.0
control_rate: 100.0
robot:
  start:
    x: -1.0
    y: -1.0
    theta: 0.7853981633974483
reference:
  kind: segments
  start:
    x: 0.0
    y: 0.0
    theta: 0.0
  segments:
  - kind: line
    speed: 0.5
    duration: 8.0
  - kind: stop
    duration: 6.0
  - kind: arc
    speed: 0.5
    radius: 1.0
    duration: 6.0
  - kind: turn
    rate: 0.5
    duration: 3.0
  - kind: line
    speed: -0.3
    duration: 5.0
analysis:
  settle_time: 5.0
  peak_threshold: 1.0
leaderboard:
  task: stop-and-go
  controller: kanayama
controller:
  kind: kanayama
  kx: 1.0
  ky: 4.0
  ktheta: 4.0
