# No hand for a long while (the robot keeps holding the object), then the right hand comes out.
name: late_hand
duration: 32.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 16.0, right: 0.0}
  - {t: 17.5, right: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: right}
