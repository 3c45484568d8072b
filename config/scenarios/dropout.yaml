# The right hand comes out; mid-reach perception goes silent for 1 s (tracker dropout), then comes
# back with the hand still out: the robot must still hand over to the right.
name: dropout
duration: 28.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, right: 0.0}
  - {t: 8.5, right: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: [[9.5, 10.5]]}
expect: {outcome: right}
