# The left hand comes out; mid-reach the person turns away (the robot must abort and keep the
# object), then comes back facing the robot and offers the left hand again: handover to the left.
name: turn_away
duration: 26.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 7.6, left: 1.0}
  - {t: 7.9, left: 1.0, yaw: 3.14159}
  - {t: 8.4, left: 0.0, yaw: 0.0}
  - {t: 13.0, yaw: 0.0}
  - {t: 13.6, yaw: 3.14159}
  - {t: 14.5, left: 0.0}
  - {t: 15.1, left: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: left}
