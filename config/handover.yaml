# The handover graph, the PSM parameters and the cue -> (bias, greediness) mapping of psm_node.
# Read by handover_node.decision.config.load_handover_config (errors name the offending field).
# States and transitions (left/right are the person's hands). holding <-> offer_* is a pair of
# opposite edges: the way back lets the robot abort after a completed reach.
graph:
  states: [home, at_object, holding, offer_left, offer_right]
  transitions:
    - [home, at_object]
    - [at_object, holding]
    - [holding, offer_left]
    - [holding, offer_right]
    - [offer_left, home]
    - [offer_right, home]
    - [offer_left, holding]
    - [offer_right, holding]

# phase_state_machine.PSMParams keyword arguments. alpha ~ 4/s: a transition takes ~1.2 s.
psm:
  alpha: 4.0
  filter_time_constant: 0.02
  dt: 0.002

# Speed exponents A (phase_state_machine set_speed), 'from->to' or state name -> exponent.
speed: {}

# Cue -> input mapping. Names available in the expressions: the cues (readiness, proximity,
# facing, extension_left, extension_right, contact_left, contact_right, disengaged, all in [0, 1])
# and the gains below (ROS parameters gains.<name> of psm_node, changeable at run time).
# Syntax: numbers, names, + - *, parentheses, min(...), max(...), clip(x, lo, hi).
mapping:
  gains:
    b_start: 0.02       # home -> at_object: go for the object on start
    b_grasp: 0.001      # at_object -> holding: grasp and lift once at the object
    b_hesitant: 0.002   # ready, no hand out: small bias to both offers
    b_reach: 0.3        # a hand out: bias to that side
    b_release: 0.3      # hand at the TCP while offering: release and retract
    b_abort: 0.2        # disengaged (or walked off) after a completed reach: back to holding
    b_switch: 0.2       # the other hand out after a completed reach: back to holding
    g_glance: 0.0       # not ready, not yet disengaged (a glance away): the reach halts
    g_abort: -5.0       # disengaged or walked off: reverse and balance (abort, keep the object)
    g_hesitant: 0.0     # ready, no hand out: halts, creeps on the bias (invites the person)
    g_decisive: 6.5     # this hand out, the other not
    g_wrong: -1.0       # the other hand out, this not: reverse a wrong-side start
    g_both: 8.0         # both hands out: choose swiftly
    preference: 1.0     # the robot's preferred hand: 1 the person's right, -1 the left, 0 none
    b_tie: 0.1          # both hands out: extra bias towards the preferred hand (breaks the tie)
    # Ready, no hand out: the robot leads towards its preferred hand. decisiveness 0 (hesitant):
    # it creeps there on b_lead and halts (g_hesitant), an ambiguous start that invites the
    # person to show a hand and follows it; 1 (decisive): a committed reach (bias b_reach,
    # greediness g_decisive) to the preferred offer, where it waits for the person's hand.
    # b_lead 0 (no lean while nobody shows a hand) is the behaviour the scripted suite measures;
    # psm-handover-negotiate runs with b_lead 0.004.
    decisiveness: 0.0
    b_lead: 0.0
  bias:
    home->at_object: b_start
    at_object->holding: b_grasp
    holding->offer_left: >-
      readiness * (b_hesitant + b_reach * extension_left
                   + b_tie * max(-preference, 0) * extension_left * extension_right
                   + max(-preference, 0) * (1 - extension_left) * (1 - extension_right)
                     * (b_lead + decisiveness * (b_reach - b_lead)))
    holding->offer_right: >-
      readiness * (b_hesitant + b_reach * extension_right
                   + b_tie * max(preference, 0) * extension_left * extension_right
                   + max(preference, 0) * (1 - extension_left) * (1 - extension_right)
                     * (b_lead + decisiveness * (b_reach - b_lead)))
    offer_left->home: b_release * contact_left
    offer_right->home: b_release * contact_right
    offer_left->holding: >-
      b_abort * clip(2 * (1 - readiness) * max(disengaged, 1 - proximity) - 0.5, 0, 1)
      + b_switch * readiness * extension_right * (1 - extension_left) * (1 - contact_left)
    offer_right->holding: >-
      b_abort * clip(2 * (1 - readiness) * max(disengaged, 1 - proximity) - 0.5, 0, 1)
      + b_switch * readiness * extension_left * (1 - extension_right) * (1 - contact_right)
  # Patience: a person who looks away (readiness drops while still near) makes a reach halt
  # (g_glance) and a completed offer wait; only once they have not been ready for longer than a
  # glance (disengaged, cues.disengage_after) or have stepped back (1 - proximity) does the robot
  # abort. Stale perception is "not ready" and, after the same time, "disengaged".
  # The abort of a completed offer has a dead zone: a = (1 - readiness) * max(disengaged,
  # 1 - proximity) below 0.25 gives no bias, 0.75 the full b_abort. Without it a person at
  # partial readiness (1.4 m away) made the resting offer leave for holding every ~6 s and come
  # back (an offer is a resting state, so any bias moves it).
  greediness:
    # home neutral (0) without a contact: an offer is a resting state (with the plain 1 it is a
    # saddle towards home, and after ~8 s of waiting the machine left it for home untouched)
    home: max(contact_left, contact_right)
    offer_left: >-
      (1 - readiness) * (g_glance + (g_abort - g_glance) * max(disengaged, 1 - proximity))
      + readiness * ((g_hesitant + decisiveness * max(-preference, 0) * g_decisive)
                     * (1 - extension_left) * (1 - extension_right)
                     + g_decisive * extension_left * (1 - extension_right)
                     + g_wrong * (1 - extension_left) * extension_right
                     + g_both * extension_left * extension_right)
    offer_right: >-
      (1 - readiness) * (g_glance + (g_abort - g_glance) * max(disengaged, 1 - proximity))
      + readiness * ((g_hesitant + decisiveness * max(preference, 0) * g_decisive)
                     * (1 - extension_left) * (1 - extension_right)
                     + g_decisive * extension_right * (1 - extension_left)
                     + g_wrong * (1 - extension_right) * extension_left
                     + g_both * extension_left * extension_right)
  default_greediness: 1.0
  bias_range: [-1.0, 1.0]
  greediness_range: [-5.0, 20.0]

# Task bookkeeping done by the runner (not the PSM): a handover counts once a release
# transition (release state -> home) dominates past count_phase; after max_handovers the start
# biases are forced to 0 and the greediness of their targets to done_greediness (-1 reverses a
# departure already under way), so the robot stays home.
handover:
  max_handovers: 1
  home: home
  release_states: [offer_left, offer_right]
  start_transitions: [home->at_object]
  count_phase: 0.5
  done_greediness: -1.0
  # A release that has begun (a release transition dominant past this phase) keeps home's
  # greediness at release_greediness until it ends: the gripper opens during the release, so it
  # must not halt when the hand with the object leaves the gripper (mapping: home is neutral
  # without a contact).
  release_latch_phase: 0.05
  release_greediness: 1.0
  # A latched release that the controller's release interlock refuses (the gripper would open
  # with no hand at it: /handover/release_refused) for release_block_time seconds while the hand
  # of that side is away is reversed to its offer: home's greediness is blocked_greediness until
  # the offer dominates again or the hand is back. A handover counted for it is taken back.
  release_block_time: 0.1
  blocked_greediness: -1.0
  # The discrete baseline (behaviour fsm) reads each cue as a condition, 1 at or above this and
  # 0 below, like a state machine's guards ("left hand out"). 0: it sees the graded cues and
  # commits at the first trace of a drive (its hair-trigger variant).
  fsm_cue_threshold: 0.5
  # The baseline with a default transition (behaviour fsm_timeout): ready, holding and no hand
  # out for this long (s), it commits to the preferred hand (mapping gains.preference) as a
  # decisive reach, irreversibly: it completes the offer, and the other hand then makes it
  # retract to holding and offer again.
  fsm_commit_timeout: 2.0
