# The left hand comes out, then mid-reach the person turns away (the robot must abort and keep the
# object), comes back facing the robot and offers the left hand again: handover to the left.
name: turn_away
duration: 34.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 8.5, left: 1.0}
  - {t: 9.5, left: 1.0, yaw: 3.14159}
  - {t: 11.0, left: 0.0, yaw: 0.0}
  - {t: 16.0, yaw: 0.0}
  - {t: 17.5, yaw: 3.14159}
  - {t: 19.0, left: 0.0}
  - {t: 20.5, left: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: left}
