# The person stands a little too far away and holds the left hand out: the robot completes its
# reach to the nearest pose it can get to (no contact, so no release); then the person turns and
# walks away. The robot must withdraw and keep the object: no handover.
name: walk_away_after_reach
duration: 22.0
seed: 0
person:
  start: {x: 1.5, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 7.6, left: 1.0}
  - {t: 11.0, left: 1.0, x: 1.5, yaw: 3.14159}
  - {t: 11.6, left: 0.0, x: 1.6, yaw: 0.0}
  - {t: 15.0, x: 2.6}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: none}
