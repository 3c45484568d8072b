# The left hand comes out; while the robot is reaching for it (about a third of the way), the
# person pulls it back and offers the right hand instead: the robot must switch sides mid-reach.
name: switch_left_to_right
duration: 24.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 7.6, left: 1.0}
  - {t: 7.9, left: 1.0, right: 0.0}
  - {t: 8.4, left: 0.0, right: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: right}
