"""Frozen, validated configuration of the motion layer (``config/motion.yaml``, key ``motion``)."""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Any

import numpy as np

from handover_node.config_files import config_file, read_yaml
from handover_node.errors import ConfigError
from handover_node.robot import GRIPPER_MAX_OPENING

__all__ = ['KeyPose', 'GripperProfile', 'StateSpec', 'TransitionSpec', 'DemoConfig',
           'ProMPConfig', 'MixerConfig', 'HandConfig', 'GripperConfig', 'LimitConfig',
           'TempoConfig', 'MotionConfig']


#: The demonstration profiles over the phase (handover_node.motion.demos.PROFILES).
DEMO_PROFILES = ('phase', 'min_jerk')


def _positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ConfigError(f'{name} must be a finite number > 0, got {value!r}')


def _unit(name: str, value: float) -> None:
    if not (0.0 <= value <= 1.0):
        raise ConfigError(f'{name} must be in [0, 1], got {value!r}')


@dataclasses.dataclass(frozen=True)
class KeyPose:
    """A key pose: a TCP position (m, gripper pointing down) or a joint vector (rad)."""

    name: str
    position: tuple[float, ...] | None = None
    joints: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        """Validate: exactly one of position (3,) and joints (7,)."""
        if (self.position is None) == (self.joints is None):
            raise ConfigError(f'key_poses.{self.name}: give exactly one of position, joints')
        if self.position is not None and len(self.position) != 3:
            raise ConfigError(f'key_poses.{self.name}.position must have 3 values')
        if self.joints is not None and len(self.joints) != 7:
            raise ConfigError(f'key_poses.{self.name}.joints must have 7 values')


@dataclasses.dataclass(frozen=True)
class GripperProfile:
    """Finger opening moving from ``start`` to ``end`` (m) with a smoothstep over [z0, z1]."""

    start: float
    end: float
    z0: float = 0.0
    z1: float = 1.0

    def __post_init__(self) -> None:
        """Validate the phase window."""
        if not (0.0 <= self.z0 < self.z1 <= 1.0):
            raise ConfigError(f'gripper phase window must satisfy 0 <= z0 < z1 <= 1, got '
                              f'{self.z0}, {self.z1}')

    def value(self, z: float) -> float:
        """Return the opening (m) at phase z."""
        s = min(max((z - self.z0) / (self.z1 - self.z0), 0.0), 1.0)
        s = s * s * (3.0 - 2.0 * s)
        return self.start + (self.end - self.start) * s


@dataclasses.dataclass(frozen=True)
class StateSpec:
    """A state goal: key pose name, gripper opening (m), optional tracked hand."""

    name: str
    pose: str
    gripper: float
    hand: str | None = None

    def __post_init__(self) -> None:
        """Validate the hand side."""
        if self.hand not in (None, 'left', 'right'):
            raise ConfigError(f'states.{self.name}.hand must be left, right or absent, '
                              f'got {self.hand!r}')


@dataclasses.dataclass(frozen=True)
class TransitionSpec:
    """A transition primitive: vias ``(pose, phase)`` between its end states and a gripper."""

    source: str
    target: str
    vias: tuple[tuple[str, float], ...]
    gripper: GripperProfile

    def __post_init__(self) -> None:
        """Validate the via phases (strictly increasing inside (0, 1))."""
        ph = [p for _, p in self.vias]
        if any(not (0.0 < p < 1.0) for p in ph) or any(b <= a for a, b in zip(ph, ph[1:])):
            raise ConfigError(f'transitions.{self.name}.vias phases must increase inside (0, 1),'
                              f' got {ph}')

    @property
    def name(self) -> str:
        """``'source->target'``."""
        return f'{self.source}->{self.target}'


@dataclasses.dataclass(frozen=True)
class DemoConfig:
    """Demonstration generation: count, samples, seed, variation and the profile over the phase.

    ``profile`` is ``phase`` (segments that follow the phase, at rest at via points) or
    ``min_jerk`` (minimum-jerk segments over the phase); see :mod:`handover_node.motion.demos`.
    """

    n_demos: int = 20
    n_samples: int = 101
    seed: int = 0
    pos_std: float = 0.01
    offer_std: float = 0.06
    joint_std: float = 0.01
    phase_std: float = 0.03
    profile: str = 'min_jerk'

    def __post_init__(self) -> None:
        """Validate counts, spreads and the profile."""
        if self.profile not in DEMO_PROFILES:
            raise ConfigError(f'demos.profile must be one of {", ".join(DEMO_PROFILES)}, got '
                              f'{self.profile!r}')
        if self.n_demos < 2:
            raise ConfigError(f'demos.n_demos must be >= 2, got {self.n_demos}')
        if self.n_samples < 20:
            raise ConfigError(f'demos.n_samples must be >= 20, got {self.n_samples}')
        for f in ('pos_std', 'offer_std', 'joint_std', 'phase_std'):
            if not getattr(self, f) >= 0:
                raise ConfigError(f'demos.{f} must be >= 0, got {getattr(self, f)!r}')


@dataclasses.dataclass(frozen=True)
class ProMPConfig:
    """ProMP basis and regularisation."""

    n_basis: int = 15
    ridge: float = 1e-6
    cov_reg: float = 1e-4

    def __post_init__(self) -> None:
        """Validate."""
        if self.n_basis < 3:
            raise ConfigError(f'promp.n_basis must be >= 3, got {self.n_basis}')
        _positive('promp.ridge', self.ridge)
        _positive('promp.cov_reg', self.cov_reg)


@dataclasses.dataclass(frozen=True)
class MixerConfig:
    """Mixer: method, covariance floor, state-goal spread, smallest mixed weight."""

    method: str = 'regularised'
    min_std: float = 0.01
    goal_std: float = 0.05
    exponent: float = 2.0
    min_weight: float = 1e-4

    def __post_init__(self) -> None:
        """Validate."""
        if self.method not in ('regularised', 'product'):
            raise ConfigError(f"mixer.method must be 'regularised' or 'product', "
                              f'got {self.method!r}')
        _positive('mixer.min_std', self.min_std)
        _positive('mixer.goal_std', self.goal_std)
        _positive('mixer.exponent', self.exponent)
        if not (0.0 <= self.min_weight < 0.1):
            raise ConfigError(f'mixer.min_weight must be in [0, 0.1), got {self.min_weight!r}')


@dataclasses.dataclass(frozen=True)
class HandConfig:
    """Handover location: TCP offset above the hand, re-IK thresholds, conditioning spread.

    ``follow_min_extension``, ``follow_readiness_drop``: an offer goal follows its perceived hand
    only while the person offers that hand: its extension cue at least ``follow_min_extension``
    and the readiness cue no more than ``follow_readiness_drop`` below its highest value since
    the hand came out (a person standing far or at an angle is followed; one starting to turn
    away is not). Otherwise the goal holds where the hand was last offered, so a reach being
    called off never chases a hand that is being pulled back or swept aside by a turning torso.
    ``follow_min_extension`` 0 and ``follow_readiness_drop`` 1 follow the hand always.
    ``max_speed`` (m/s): the goal moves towards the perceived hand at most this
    fast (0: jumps), from the default offer pose on the first solve, so a hand swept aside by a
    turning torso in the moment before the readiness cue drops, or a perception glitch, moves
    the goal by centimetres, while a person adjusting their hand is followed. With the tempo
    governor on the speed is ``max_speed`` times the tempo: the goal's motion is part of the
    reference a slowed phase slows.

    A hand the person is still bringing out is a moving target. ``wait_speed`` (m/s): while the
    perceived hand, within ``lead_radius`` of its goal, comes towards the TCP faster than this,
    the goal does not move away from the TCP towards it (the hand would pass the goal and stop
    nearer the arm, and the goal would have to come back); it moves sideways as usual.
    ``catch_up`` (m/s): while the hand moves, its goal moves at most this much faster than the
    hand (the hand's speed from the changes of its perceived position; times the tempo with the
    governor), so that a goal behind a hand moving sideways near the TCP closes in slowly
    instead of at ``max_speed``. 0 turns either off.

    Who picks the handover location: when the person offers a hand, the arm may already be on
    its way to that offer (a robot that leads). If it has gone at least ``lead_progress`` of the
    way (the offer state's activation plus activation × phase of the reaches into it), its
    offer goal *leads*: it holds where it is for the person's hand to come, while the hand is
    within ``lead_radius`` (m) of the handover point of that goal and for at most
    ``lead_patience`` (s); after that, or for a hand further away, the goal follows the hand.
    A robot that had not gone that far follows the hand at once. ``lead_patience`` 0 never
    leads.
    """

    tcp_offset: float = 0.05
    min_move: float = 0.005
    min_interval: float = 0.02
    via_std: float = 1e-4
    follow_min_extension: float = 0.9
    follow_readiness_drop: float = 0.02
    max_speed: float = 0.3
    lead_progress: float = 0.5
    lead_radius: float = 0.2
    lead_patience: float = 3.0
    wait_speed: float = 0.0
    catch_up: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        if not (0 <= self.tcp_offset < 0.5):
            raise ConfigError(f'hand.tcp_offset must be in [0, 0.5) m, got {self.tcp_offset}')
        if not (self.min_move >= 0 and self.min_interval >= 0):
            raise ConfigError('hand.min_move and hand.min_interval must be >= 0')
        _positive('hand.via_std', self.via_std)
        for f in ('max_speed', 'wait_speed', 'catch_up'):
            if not (isinstance(getattr(self, f), (int, float))
                    and 0.0 <= getattr(self, f) <= 10.0):
                raise ConfigError(f'hand.{f} must be in [0, 10] m/s, got {getattr(self, f)!r}')
        for f in ('follow_min_extension', 'follow_readiness_drop', 'lead_progress'):
            if not (0.0 <= getattr(self, f) <= 1.0):
                raise ConfigError(f'hand.{f} must be in [0, 1], got {getattr(self, f)}')
        if not (0.0 <= self.lead_radius <= 1.0):
            raise ConfigError(f'hand.lead_radius must be in [0, 1] m, got {self.lead_radius}')
        if not (0.0 <= self.lead_patience <= 60.0):
            raise ConfigError(f'hand.lead_patience must be in [0, 60] s, got '
                              f'{self.lead_patience}')


@dataclasses.dataclass(frozen=True)
class GripperConfig:
    """Finger opening (m per finger) for open/closed, the rate limit (m/s), the release interlock.

    Release interlock: while the fingers are held open wider than commanded by more than
    ``grasp_detect`` (m; something is between them), the gripper opens only with a perceived hand
    within ``release_radius`` (m) of the TCP. A hand pulled back or swept away during the release
    then leaves the object in the gripper instead of dropping it. ``release_radius`` 0 disables it.
    The object counts as held until the command is ``grasp_detect`` wider than the opening the
    object held the fingers at: the fingers have then let go of it. A new grasp is detected only
    while the gripper closes or is closed (its command not rising, and below ``open`` less
    ``grasp_detect``): fingers of an opening or open gripper pushed apart by the object the
    hand carries away are no grasp.
    """

    open: float = GRIPPER_MAX_OPENING
    closed: float = 0.0
    rate: float = 0.1
    release_radius: float = 0.07
    grasp_detect: float = 0.005

    def __post_init__(self) -> None:
        """Validate."""
        for f in ('open', 'closed'):
            if not (0.0 <= getattr(self, f) <= GRIPPER_MAX_OPENING):
                raise ConfigError(f'gripper.{f} must be in [0, {GRIPPER_MAX_OPENING}] m, got '
                                  f'{getattr(self, f)}')
        _positive('gripper.rate', self.rate)
        if not (0.0 <= self.release_radius <= 0.5):
            raise ConfigError(f'gripper.release_radius must be in [0, 0.5] m, got '
                              f'{self.release_radius}')
        _positive('gripper.grasp_detect', self.grasp_detect)


@dataclasses.dataclass(frozen=True)
class LimitConfig:
    """Margins on Franka's limits and the tracker gains of the limit filter."""

    position_margin: float = 0.05
    velocity_scale: float = 0.9
    acceleration_scale: float = 0.9
    jerk_scale: float = 0.9
    target_margin: float = 0.01
    kp: float = 6.0
    kv: float = 30.0
    velocity_feedforward: float = 1.0

    def __post_init__(self) -> None:
        """Validate."""
        if not (0.0 <= self.position_margin < 0.5):
            raise ConfigError(f'limits.position_margin must be in [0, 0.5) rad, got '
                              f'{self.position_margin}')
        for f in ('velocity_scale', 'acceleration_scale', 'jerk_scale'):
            v = getattr(self, f)
            if not (0.0 < v <= 1.0):
                raise ConfigError(f'limits.{f} must be in (0, 1], got {v}')
        if not (0.0 <= self.target_margin < 0.5):
            raise ConfigError(f'limits.target_margin must be in [0, 0.5), got '
                              f'{self.target_margin}')
        _positive('limits.kp', self.kp)
        _positive('limits.kv', self.kv)
        _unit('limits.velocity_feedforward', self.velocity_feedforward)


@dataclasses.dataclass(frozen=True)
class TempoConfig:
    """The tempo governor (:mod:`handover_node.motion.tempo`): when the phase must slow.

    ``velocity_share`` of the joint velocity limits bounds the reference's velocity and
    ``acceleration_share`` of the acceleration limits the acceleration its path's curvature
    asks for (at the tempo, it scales with κ²); the TCP speed bound is
    ``near_speed`` (m/s) within ``near_distance`` (m) of the person's nearest hand, rising
    linearly to ``far_speed`` at ``far_distance``. The tempo falls at up to ``fall_rate`` and
    rises at up to ``rise_rate`` per second, never below ``min_tempo``. The TCP bound is taken at
    the distance the TCP would reach ``lookahead`` seconds on at its current speed, so that the
    tempo falls before the TCP is there, not after. ``enabled: false`` runs
    the phase at full tempo always (the limit filter alone then shapes what exceeds the limits).
    """

    enabled: bool = False
    velocity_share: float = 0.6
    acceleration_share: float = 0.6
    near_distance: float = 0.10
    near_speed: float = 0.09
    far_distance: float = 0.35
    far_speed: float = 0.8
    min_tempo: float = 0.05
    fall_rate: float = 8.0
    rise_rate: float = 2.0
    lookahead: float = 0.15

    def __post_init__(self) -> None:
        """Validate."""
        if not isinstance(self.enabled, bool):
            raise ConfigError(f'tempo.enabled must be true or false, got {self.enabled!r}')
        for f in ('velocity_share', 'acceleration_share', 'min_tempo'):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and 0.0 < v <= 1.0):
                raise ConfigError(f'tempo.{f} must be in (0, 1], got {v!r}')
        for f in ('near_distance', 'near_speed', 'far_speed', 'fall_rate', 'rise_rate'):
            _positive(f'tempo.{f}', getattr(self, f))
        if not (isinstance(self.lookahead, (int, float)) and 0.0 <= self.lookahead <= 1.0):
            raise ConfigError(f'tempo.lookahead must be in [0, 1] s, got {self.lookahead!r}')
        if not self.far_distance > self.near_distance:
            raise ConfigError(f'tempo.far_distance must exceed near_distance '
                              f'({self.near_distance}), got {self.far_distance}')
        if not self.far_speed >= self.near_speed:
            raise ConfigError(f'tempo.far_speed must be >= near_speed ({self.near_speed}), '
                              f'got {self.far_speed}')


@dataclasses.dataclass(frozen=True)
class MotionConfig:
    """The whole motion configuration."""

    key_poses: dict[str, KeyPose]
    states: dict[str, StateSpec]
    transitions: dict[str, TransitionSpec]
    command_rate: float = 250.0
    demos: DemoConfig = DemoConfig()
    promp: ProMPConfig = ProMPConfig()
    mixer: MixerConfig = MixerConfig()
    hand: HandConfig = HandConfig()
    gripper: GripperConfig = GripperConfig()
    limits: LimitConfig = LimitConfig()
    tempo: TempoConfig = TempoConfig()

    def __post_init__(self) -> None:
        """Validate the cross references (poses of states and vias, end states of transitions)."""
        _positive('command_rate', self.command_rate)
        for s in self.states.values():
            if s.pose not in self.key_poses:
                raise ConfigError(f'states.{s.name}.pose: unknown key pose {s.pose!r}')
        for t in self.transitions.values():
            for end in (t.source, t.target):
                if end not in self.states:
                    raise ConfigError(f'transitions.{t.name}: unknown state {end!r}')
            for pose, _ in t.vias:
                if pose not in self.key_poses:
                    raise ConfigError(f'transitions.{t.name}.vias: unknown key pose {pose!r}')

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> 'MotionConfig':
        """Build from the ``motion:`` mapping of ``config/motion.yaml``."""
        d = dict(d)
        grip = GripperConfig(**d.get('gripper', {}))
        named = {'open': grip.open, 'closed': grip.closed}

        def opening(v: Any, where: str) -> float:
            if isinstance(v, str):
                if v not in named:
                    raise ConfigError(f'{where}: gripper must be open, closed or metres, got '
                                      f'{v!r}')
                return named[v]
            m = float(v)
            if not 0.0 <= m <= GRIPPER_MAX_OPENING:   # also NaN
                raise ConfigError(f'{where}: gripper must be open, closed or metres in [0, '
                                  f'{GRIPPER_MAX_OPENING}], got {v!r}')
            return m

        poses = {}
        for k, v in d.get('key_poses', {}).items():
            poses[k] = KeyPose(k, tuple(v['position']) if 'position' in v else None,
                               tuple(v['joints']) if 'joints' in v else None)
        states = {k: StateSpec(k, v['pose'], opening(v.get('gripper', 'open'), f'states.{k}'),
                               v.get('hand')) for k, v in d.get('states', {}).items()}
        trans = {}
        for k, v in d.get('transitions', {}).items():
            if '->' not in k:
                raise ConfigError(f"transitions: key {k!r} must be 'from->to'")
            src, dst = k.split('->', 1)
            g = v.get('gripper', ['open', 'open', 0.0, 1.0])
            prof = GripperProfile(opening(g[0], k), opening(g[1], k), float(g[2]), float(g[3]))
            vias = tuple((str(p), float(z)) for p, z in v.get('vias', []))
            trans[k] = TransitionSpec(src, dst, vias, prof)
        return cls(key_poses=poses, states=states, transitions=trans,
                   command_rate=float(d.get('command_rate', 250.0)),
                   demos=DemoConfig(**d.get('demos', {})),
                   promp=ProMPConfig(**d.get('promp', {})),
                   mixer=MixerConfig(**d.get('mixer', {})),
                   hand=HandConfig(**d.get('hand', {})), gripper=grip,
                   limits=LimitConfig(**d.get('limits', {})),
                   tempo=TempoConfig(**d.get('tempo', {})))

    @classmethod
    def from_yaml(cls, path: str | pathlib.Path | None = None) -> 'MotionConfig':
        """Load ``config/motion.yaml`` (default: the package's own)."""
        p = pathlib.Path(path) if path is not None else config_file('motion.yaml')
        try:
            return cls.from_dict(_motion_mapping(p, ()))
        except (ValueError, TypeError, KeyError) as exc:
            raise ConfigError(f'{p}: {exc}') from exc


def _motion_mapping(path: pathlib.Path, seen: tuple) -> dict[str, Any]:
    """Return the ``motion:`` mapping of a file, merged over that of its ``base:`` file.

    ``base`` (a path relative to the file) lets a file state only what differs from another:
    its ``motion:`` entries replace the base's, mapping by mapping.
    """
    doc = read_yaml(path)
    if not isinstance(doc, dict) or not isinstance(doc.get('motion'), dict):
        raise ConfigError(f'{path}: expected a top-level "motion:" mapping')
    base = doc.get('base')
    if base is None:
        return doc['motion']
    if not isinstance(base, str):
        raise ConfigError(f'{path}: base: expected a file name, got {base!r}')
    base_path = (path.parent / base).resolve()
    if base_path in seen or base_path == path.resolve():
        raise ConfigError(f'{path}: base: {base} includes itself')
    return _merge(_motion_mapping(base_path, seen + (path.resolve(),)), doc['motion'])


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Return ``base`` with ``over`` merged in (mappings recursively, other values replaced)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out
