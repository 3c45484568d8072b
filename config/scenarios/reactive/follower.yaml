# A reactive person (sim_bridge.reactive_person) who lets the robot lead: once it sees the robot
# holding the object it watches where the gripper heads and offers that hand; it has no
# preference of its own and, after 6 s without a lead, offers a hand drawn from the seed.
name: follower
duration: 14.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
  model: reactive
  profile: {role: follower, preference: none, patience: 6.0, reaction_time: 0.3,
            motion_time: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: right}
