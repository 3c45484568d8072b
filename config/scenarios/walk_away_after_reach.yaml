# The left hand comes out fully (the person's reach completed), then the person withdraws it,
# turns and walks away: no handover, the robot keeps the object.
name: walk_away_after_reach
duration: 26.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 8.5, left: 1.0}
  - {t: 9.5, left: 1.0, x: 1.1, yaw: 3.14159}
  - {t: 11.0, left: 0.0, x: 1.4, yaw: 0.0}
  - {t: 15.0, x: 2.5}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: none}
