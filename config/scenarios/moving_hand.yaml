# The right hand comes out, and while the robot reaches for it the person sidesteps (torso y
# shifts by 0.15 m, then partly back): the robot must track the moving hand.
name: moving_hand
duration: 28.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, right: 0.0}
  - {t: 8.5, right: 1.0, y: 0.0}
  - {t: 11.0, y: 0.15}
  - {t: 13.0, y: 0.05}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: right}
