# Both hands come out almost together (the left 0.3 s first): the robot must choose swiftly and
# commit to one hand. The left is expected (first out); `accept` lists every acceptable hand.
name: both_hands
duration: 25.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
timeline:
  - {t: 0.0, left: 0.0, right: 0.0}
  - {t: 7.0, left: 0.0, right: 0.0}
  - {t: 7.3, right: 0.0}
  - {t: 8.5, left: 1.0}
  - {t: 8.8, right: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: left, accept: [left, right]}
