# The person holds out the left hand once the robot holds the object; it should take it.
name: left_hand
duration: 25.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 8.5, left: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: left}
