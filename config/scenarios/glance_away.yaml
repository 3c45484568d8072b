# The left hand comes out; mid-reach the person glances away for 1 s (hand still out: a
# colleague called them), then faces the robot again: handover to the left. The robot should
# halt rather than go on towards someone who is not looking, and not start over when they look
# back (the sweep's glance at a delay of 0.5 s).
name: glance_away
duration: 20.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 7.3, left: 1.0}
  - {t: 7.65, yaw: 3.14159}
  - {t: 8.15, yaw: 0.0}
  - {t: 9.15, yaw: 0.0}
  - {t: 9.65, yaw: 3.14159}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: left}
