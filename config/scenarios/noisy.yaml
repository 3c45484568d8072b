# The left hand comes out, perceived with 1.5 cm (std) Gaussian noise on every position.
name: noisy
duration: 25.0
seed: 7
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0}
  - {t: 8.5, left: 1.0}
perception: {rate: 30.0, noise: 0.015, dropouts: []}
expect: {outcome: left}
