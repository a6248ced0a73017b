"""Operator fuzzing: seeded random joystick timelines, run in closed loop and checked.

An operator fuzz campaign drives the humanoid with random but plausible operator
timelines (the scenario ``operator:`` contract, see ``systems/operator/joystick.py``), simulates
each one (``diagrams.humanoid_diagram``, no Meshcat) and checks its log for failures:

* :func:`random_timeline` -- a seeded random timeline for two joysticks;
* :func:`check_log` / :func:`find_failures` -- the failure causes in one log;
* :func:`run_one` -- one seed, built, simulated and checked (a :class:`FuzzResult`);
* :func:`run_campaign` -- many seeds in a process pool; every failing timeline is saved
  as a scenario YAML that replays with ``foot-teleop simulate <file>``.

Two starts (:data:`STARTS`): ``standing`` (CS, both feet down) and ``experiment1``
(its LS stance: left support, the right foot free 3 cm up; its own operator timeline is
replaced by the random one), for either robot (:data:`START_SCENARIOS`: the project's
model loads the shipped ``standing``/``experiment1``, JVRC-1 ``jvrc1_standing``/
``jvrc1_experiment1``). The checks take the soles from the log (its ``sole_polygon_*``
keys) and the joint limits from the robot's model (:func:`model_limits`).

**The timelines.** Each joystick plays a sequence of segments 0.3-5 s long with gaps
between them, so at most two segments overlap at any time, and the second joystick never
drives a target the first one drives at the same time. Levers are full range: each axis
uniform in [-1, 1], 10 % of the axes exactly 0 and 10 % exactly +-1. Upper-body segments
(head, hands, torso; translate or rotate, 50/50) fill both joysticks. The feet are driven
only by *foot plans* on the first joystick, and this is an explicit bias toward useful
foot commands (uniformly random foot levers almost never reach single support: a lift
needs about 3 s of continuous full lever just to shift the CoM reference onto the other
sole). A foot plan, after the paper's stepping procedure (Transitions 1-10):

1. *lift* (from CS or xBS): optionally (30 %, from CS only) the support foot pressed down
   first, then the free foot's translate z lever held up (z in [0.5, 1]) for long enough
   that the CoM reference reaches the support sole centre (the supervisor's
   ``com_shift_speed`` 0.03 m/s at full lever, :data:`LIFT_EXTRA` lever seconds more),
   so that the supervisor goes LBS -> LS (or RBS -> RS) and the foot rises about 2-10 cm;
2. *move* the free foot: 0-3 segments of translate (60 %) or rotate, full-range levers,
   each axis then scaled down so that the foot is predicted to stay within
   :data:`FREE_FOOT_BOX` of where it lifted (x, y, height above the ground, roll/pitch and
   yaw); then, 75 % of the time, a rotate segment that levels the sole again (the rest
   land tilted, by at most 0.15 rad);
3. *down*: translate z in [-1, -0.4] for long enough to land (the last 5 mm at the
   supervisor's 5 mm/s landing speed) and load the foot (LS -> LBS), with 1-2.5 s to spare;
4. 50 % of the time a ``return_to_cs`` event 0.2-1.5 s later (Transition 10).

From ``standing`` 85 % of the timelines start a foot plan in their first 4 s; after each
plan another follows 60 % of the time, if 8 s remain. From ``experiment1`` the first plan
starts at step 2 with the right foot (already free, 3 cm up: no lift command for it, and
no command for the loaded left foot until the right foot is down); a later plan lifts
the right foot again from LBS, or either foot after a return to CS. The generator keeps a
rough model of the supervisor (:class:`_Predicted`: state, CoM reference, free sole height
bounds) to time these phases; it is a bias, not a guarantee, and the campaign reports how
many timelines reached single support. A timeline may also carry (30 %) one more
``return_to_cs`` at a random time, never during a lift or a double support that a lift
follows (there it would undo the CoM shift): in CS it does nothing, in single support the
supervisor refuses it.

**The causes** (:data:`CAUSES`, :func:`find_failures`): ``fell``, ``nan``, ``flight``,
``loaded_foot_lifted``, ``zmp_outside``, ``joint_limit``, and ``error`` (the simulation
raised). Lengths in m, forces in N, angles in rad, times in s.
"""
from __future__ import annotations

import math
import os
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from functools import lru_cache
from multiprocessing import get_context
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from systems.stepping.capture_step import CaptureStepState
from models.robot_description import ROBOTS, RobotDescription, robot_description
from systems.operator.joystick import MODES, TARGETS
from systems.zmp import convex_hull

#: The campaign's starts.
STARTS: tuple[str, ...] = ("standing", "experiment1")
#: The shipped scenario each start loads as its ``base``, per robot.
START_SCENARIOS: dict[str, dict[str, str]] = {
    "humanoid": {"standing": "standing", "experiment1": "experiment1"},
    "jvrc1": {"standing": "jvrc1_standing", "experiment1": "jvrc1_experiment1"},
}

#: Failure causes, in the order :func:`check_log` reports them.
CAUSES: tuple[str, ...] = ("fell", "nan", "flight", "loaded_foot_lifted", "zmp_outside",
                           "joint_limit", "error")

UPPER_BODY: tuple[str, ...] = ("head", "right_hand", "left_hand", "torso")
FEET: tuple[str, ...] = ("left", "right")

MIN_SEGMENT = 0.3   # s, shortest segment
MAX_SEGMENT = 5.0   # s, longest segment

# The supervisor and input device defaults both starts use (diagrams/scenario.py), for the
# generator's rough model of the supervisor only.
LINEAR_SPEED = 0.05      # m/s of a foot at full lever (input_device.max_linear_speed)
ANGULAR_SPEED = 0.2      # rad/s at full lever (input_device.max_angular_speed)
COM_SHIFT_SPEED = 0.03   # m/s of r_ref at a full foot z lever (supervisor.com_shift_speed)
LANDING_SPEED = 0.005    # m/s, the last LANDING_HEIGHT of a landing (supervisor.landing_speed)
LANDING_HEIGHT = 0.005   # m (supervisor.landing_height)

#: Lever seconds of foot lift beyond the predicted CoM shift: (least, most).
LIFT_EXTRA = (1.3, 2.0)
#: Lever seconds of the lift that the unloading of the free foot may take (LBS -> LS).
UNLOAD_ALLOWANCE = 0.8
#: Where a free foot is kept by its plan's moves (predicted): x, y offsets from where it
#: lifted (m), height above the ground (m), |roll|, |pitch| and |yaw| from level (rad).
FREE_FOOT_BOX = {"x": 0.20, "y": 0.12, "z": (0.02, 0.15), "tilt": 0.15, "yaw": 0.6}


def centre_distance(robot: RobotDescription) -> float:
    """Distance (m) between the sole centres in ``robot``'s default stance (soles at
    y = +-``robot.stance_foot_y``)."""
    y = robot.stance_foot_y
    return float(abs((y + robot.sole_center("left")[1]) - (-y + robot.sole_center("right")[1])))


def shift_rate(robot: RobotDescription) -> float:
    """Rate of r_ref's segment parameter (0 left sole centre, 1 right) per lever second."""
    return COM_SHIFT_SPEED / centre_distance(robot)


def start_scenario(start: str, robot: str = "humanoid") -> str:
    """The shipped scenario that ``start`` (of :data:`STARTS`) loads for ``robot``."""
    if start not in STARTS:
        raise ValueError(f"start {start!r}: must be one of {', '.join(STARTS)}")
    if robot not in START_SCENARIOS:
        raise ValueError(f"robot {robot!r}: must be one of {', '.join(START_SCENARIOS)}")
    return START_SCENARIOS[robot][start]


# ------------------------------------------------------------------ the generator

@dataclass
class _Predicted:
    """The generator's rough model of the supervisor, for timing foot plans.

    ``state``: ``CS``, ``BS`` (both feet down, ``support`` designated) or ``S`` (only
    ``support`` down, the other foot free); ``u``: r_ref's segment parameter (0 at the left
    sole centre, 1 at the right); ``height``: (lowest, highest) predicted height (m) of the
    free sole; ``offset``: its predicted x, y (m) from where it lifted; ``angle``: its
    predicted roll, pitch, yaw (rad) from level."""
    state: str = "CS"
    support: str = ""
    u: float = 0.5
    height: tuple[float, float] = (0.0, 0.0)
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    angle: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def free(self) -> str:
        return "right" if self.support == "left" else "left"


def _initial_prediction(start: str) -> _Predicted:
    if start == "standing":
        return _Predicted()
    if start == "experiment1":   # LS, the right foot 3 cm up, r_ref at the left sole centre
        return _Predicted(state="S", support="left", u=0.0, height=(0.03, 0.03))
    raise ValueError(f"start {start!r}: must be one of {', '.join(STARTS)}")


def _ms(t: float) -> float:
    """A time rounded to the millisecond (the YAML writes what was run)."""
    return round(float(t), 3)


def random_lever(rng: np.random.Generator) -> list[float]:
    """A full-range lever: each axis uniform in [-1, 1]; 10 % of the axes exactly 0 and
    10 % exactly +-1. Rounded to 1e-3."""
    out = []
    for _ in range(3):
        r = rng.random()
        if r < 0.1:
            out.append(0.0)
        elif r < 0.2:
            out.append(float(rng.choice((-1.0, 1.0))))
        else:
            out.append(round(float(rng.uniform(-1.0, 1.0)), 3))
    return out


def _segment(start: float, end: float, target: str, mode: str, lever) -> dict:
    return {"start": _ms(start), "end": _ms(end), "target": target, "mode": mode,
            "lever": [round(float(v), 3) + 0.0 for v in lever]}


def _overlaps(a: dict, start: float, end: float) -> bool:
    return a["start"] < end and start < a["end"]


class _Builder:
    """Builds one timeline: the first joystick's foot plans and fillers, then the second
    joystick's fillers, then the extra events."""

    def __init__(self, rng: np.random.Generator, duration: float, start: str, shift_rate: float):
        self.rng = rng
        self.duration = duration
        self.start = start
        self.shift_rate = shift_rate
        self.pred = _initial_prediction(start)
        self.first: list[dict] = []      # first joystick's segments
        self.second: list[dict] = []     # second joystick's segments
        self.events: list[dict] = []
        #: (start, end) windows in which a random return_to_cs may fire.
        self.event_windows: list[tuple[float, float]] = []

    # ---- helpers
    def uniform(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def length(self, hi: float = MAX_SEGMENT) -> float:
        return _ms(self.uniform(MIN_SEGMENT, hi))

    def gap(self, p_none: float = 0.25, hi: float = 3.0) -> float:
        return 0.0 if self.rng.random() < p_none else _ms(self.uniform(0.0, hi))

    def fill(self, segments: list[dict], a: float, b: float, *, busy: list[dict] = ()) -> None:
        """Upper-body segments with gaps in [a, b), none on a target that ``busy`` drives
        at the same time."""
        t = _ms(a + self.gap())
        while t + MIN_SEGMENT <= b:
            end = _ms(min(b, t + self.length()))
            if end - t < MIN_SEGMENT:
                break
            taken = {s["target"] for s in busy if _overlaps(s, t, end)}
            choices = [x for x in UPPER_BODY if x not in taken]
            if choices:
                target = str(self.rng.choice(choices))
                segments.append(_segment(t, end, target, str(self.rng.choice(MODES)),
                                         random_lever(self.rng)))
            t = _ms(end + self.gap())

    def held(self, t: float, total: float, target: str, mode: str, lever_of: Callable[[], list[float]],
             *, scale_axis: int, p_gap: float = 0.0) -> float:
        """Consecutive segments on ``target`` whose ``|lever[scale_axis]|`` adds up to
        ``total`` lever seconds; returns the end time. ``lever_of()`` draws each lever."""
        remaining = total
        while remaining > 1e-6:
            lever = lever_of()
            rate = abs(lever[scale_axis])
            length = min(self.length(), max(MIN_SEGMENT, remaining / rate))
            self.first.append(_segment(t, t + length, target, mode, lever))
            remaining -= rate * _ms(length)
            t = _ms(t + length)
            if remaining > 1e-6 and self.rng.random() < p_gap:
                t = _ms(t + self.uniform(0.1, 1.0))
        return t

    # ---- the foot plan (module docstring)
    def lift(self, t: float) -> float:
        p = self.pred
        if p.state == "CS":
            p.support = str(self.rng.choice(FEET))
            if self.rng.random() < 0.3:   # press the support foot down first (Transition 1/2)
                z = -self.uniform(0.5, 1.0)
                length = self.length(hi=2.5)
                self.first.append(_segment(t, t + length, f"{p.support}_foot", "translate", [0, 0, z]))
                p.u = float(np.clip(p.u + (self.shift_rate * abs(z) * length) * (-1 if p.support == "left" else 1),
                                    0.0, 1.0))
                t = _ms(t + length + self.gap(p_none=0.5, hi=1.0))
        target_u = 0.0 if p.support == "left" else 1.0
        need = abs(p.u - target_u) / self.shift_rate
        extra = self.uniform(*LIFT_EXTRA)

        def lever():
            return [0.0, 0.0, 1.0 if self.rng.random() < 0.3 else round(self.uniform(0.5, 1.0), 3)]

        t = self.held(t, need + extra, f"{p.free}_foot", "translate", lever, scale_axis=2, p_gap=0.5)
        p.state, p.u = "S", target_u
        p.height = (LINEAR_SPEED * max(0.0, extra - UNLOAD_ALLOWANCE), LINEAR_SPEED * extra)
        p.offset, p.angle = np.zeros(2), np.zeros(3)
        return t

    def move(self, t: float) -> float:
        p = self.pred
        target = f"{p.free}_foot"
        window_start = t
        for _ in range(int(self.rng.choice((0, 1, 1, 2, 2, 3)))):
            length = self.length(hi=4.0)
            lever = np.array(random_lever(self.rng))
            if self.rng.random() < 0.6:
                mode = "translate"
                box = np.array([FREE_FOOT_BOX["x"], FREE_FOOT_BOX["y"]])
                for k in range(2):   # keep the predicted offset within the box
                    lever[k] = _clip_rate(lever[k], p.offset[k], box[k], LINEAR_SPEED * length)
                zlo, zhi = FREE_FOOT_BOX["z"]
                dz = LINEAR_SPEED * length
                lo = max(-1.0, (zlo - p.height[0]) / dz)
                hi = min(1.0, (zhi - p.height[1]) / dz)
                lever[2] = float(np.clip(lever[2], min(lo, 0.0), max(hi, 0.0)))
                lever = np.round(lever, 3)
                p.offset = p.offset + LINEAR_SPEED * length * lever[:2]
                p.height = tuple(h + LINEAR_SPEED * length * lever[2] for h in p.height)
            else:
                mode = "rotate"
                limits = (FREE_FOOT_BOX["tilt"], FREE_FOOT_BOX["tilt"], FREE_FOOT_BOX["yaw"])
                for k in range(3):
                    lever[k] = _clip_rate(lever[k], p.angle[k], limits[k], ANGULAR_SPEED * length)
                lever = np.round(lever, 3)
                p.angle = p.angle + ANGULAR_SPEED * length * lever
            self.first.append(_segment(t, t + length, target, mode, lever))
            t = _ms(t + length + self.gap(p_none=0.3, hi=1.5))
        if self.rng.random() < 0.75 and np.max(np.abs(p.angle[:2])) > 0.01:   # level the sole again
            length = _ms(max(MIN_SEGMENT, np.max(np.abs(p.angle[:2])) / ANGULAR_SPEED))
            lever = [-p.angle[0] / (ANGULAR_SPEED * length), -p.angle[1] / (ANGULAR_SPEED * length), 0.0]
            self.first.append(_segment(t, t + length, target, "rotate", np.clip(lever, -1, 1)))
            p.angle[:2] = 0.0
            t = _ms(t + length + self.gap(p_none=0.5, hi=1.0))
        self.event_windows.append((window_start, t))
        return t

    def down(self, t: float) -> float:
        p = self.pred
        z = -self.uniform(0.4, 1.0)
        to_band = max(0.0, p.height[1] - LANDING_HEIGHT) / (LINEAR_SPEED * abs(z))
        landing = LANDING_HEIGHT / LANDING_SPEED
        spare = self.uniform(1.0, 2.5)
        t = self.held(t, abs(z) * (to_band + landing + spare), f"{p.free}_foot", "translate",
                      lambda: [0.0, 0.0, round(z, 3)], scale_axis=2)
        # Pressing on after the touchdown moves r_ref toward the landed foot (Transition 9).
        pressed = spare + max(0.0, p.height[1] - p.height[0]) / (2 * LINEAR_SPEED * abs(z))
        toward = 1.0 if p.free == "right" else -1.0
        p.u = float(np.clip(p.u + toward * self.shift_rate * abs(z) * pressed, 0.0, 1.0))
        p.state, p.height = "BS", (0.0, 0.0)
        if self.rng.random() < 0.5:
            at = _ms(t + self.uniform(0.2, 1.5))
            self.events.append({"at": at, "event": "return_to_cs"})
            # r_ref returns to the middle at com_shift_speed; foot commands wait for it.
            t = _ms(at + abs(p.u - 0.5) / self.shift_rate + 0.2)
            p.state, p.support, p.u = "CS", "", 0.5
            self.event_windows.append((at, t))
        return t

    def foot_plan(self, t: float) -> float:
        if self.pred.state != "S":
            t = self.lift(t)
        t = self.move(t)
        return self.down(t)

    # ---- the whole timeline
    def build(self) -> list[dict]:
        t = 0.0
        plan_at = self.uniform(0.0, 4.0 if self.start == "standing" else 3.0) \
            if self.rng.random() < 0.85 else math.inf
        if self.pred.state == "CS":
            self.event_windows.append((0.0, min(plan_at, self.duration)))
        while t < self.duration:
            if plan_at < self.duration:
                self.fill(self.first, t, plan_at)
                t = self.foot_plan(_ms(plan_at))
                plan_at = _ms(t + self.uniform(0.5, 3.0)) \
                    if self.rng.random() < 0.6 and t + 8.0 < self.duration else math.inf
                if self.pred.state == "CS":
                    self.event_windows.append((t, min(plan_at, self.duration)))
            else:
                self.fill(self.first, t, self.duration)
                if self.pred.state == "S":
                    self.event_windows.append((t, self.duration))
                t = self.duration
        self.fill(self.second, 0.0, self.duration, busy=self.first)
        if self.rng.random() < 0.3:
            windows = [(a, min(b, self.duration)) for a, b in self.event_windows if min(b, self.duration) > a]
            if windows:
                a, b = windows[int(self.rng.integers(len(windows)))]
                self.events.append({"at": _ms(self.uniform(a, b)), "event": "return_to_cs"})
        return _clipped(self.first + self.second, self.events, self.duration)


def _clip_rate(lever: float, value: float, bound: float, gain: float) -> float:
    """``lever`` reduced so that ``value + gain * lever`` stays in [-bound, bound] (never
    pushed beyond it when ``value`` is already outside)."""
    lo, hi = (-bound - value) / gain, (bound - value) / gain
    return float(np.clip(lever, min(lo, 0.0), max(hi, 0.0)))


def _clipped(segments: list[dict], events: list[dict], duration: float) -> list[dict]:
    """Segments cut at ``duration`` (dropped if then shorter than MIN_SEGMENT), events
    before it, all sorted by time."""
    out = []
    for s in segments:
        end = min(s["end"], _ms(duration))
        if end - s["start"] >= MIN_SEGMENT - 1e-9:
            out.append(dict(s, end=end))
    out += [e for e in events if e["at"] < duration]
    return sorted(out, key=lambda e: (e.get("start", e.get("at")), "at" in e))


def random_timeline(seed: int, *, duration: float = 20.0, start: str = "standing",
                    robot: str = "humanoid") -> list[dict]:
    """A seeded random operator timeline for ``duration`` s from ``start`` (one of
    :data:`STARTS`) on ``robot`` (a name of ``models.robot_description.ROBOTS``: its stance
    sets how long a lift must shift the CoM), in the scenario ``operator:`` contract:
    segments ``{start, end (s), target, mode, lever}`` and events ``{at (s), event:
    return_to_cs}``, sorted by time.

    The same seed and arguments give the same timeline. See the module docstring for the
    distribution and its explicit bias toward foot plans that reach single support.
    """
    if duration <= 0:
        raise ValueError(f"duration {duration!r}: must be > 0 s")
    start_scenario(start, robot)
    rng = np.random.default_rng(int(seed))
    return _Builder(rng, float(duration), start, shift_rate(robot_description(robot))).build()


def _yaml_entry(e: dict) -> str:
    if "event" in e:
        return f"  - {{at: {e['at']!r}, event: {e['event']}}}"
    lever = ", ".join(repr(float(v)) for v in e["lever"])
    return (f"  - {{start: {float(e['start'])!r}, end: {float(e['end'])!r}, target: {e['target']}, "
            f"mode: {e['mode']}, lever: [{lever}]}}")


def scenario_yaml(start: str, timeline: list[dict], *, duration: float, seed: int | None = None,
                  robot: str = "humanoid") -> str:
    """The scenario YAML of a fuzz run: ``base:`` the start's scenario for ``robot``
    (:func:`start_scenario`), ``duration`` (s) and the ``operator`` timeline (replacing
    the base's); replays with ``foot-teleop simulate``."""
    base = start_scenario(start, robot)
    what = f"seed {seed} " if seed is not None else ""
    lines = [f"# Operator fuzz: {what}from {base} (diagrams/operator_fuzz.py).",
             f"base: {base}",
             f"description: operator fuzz {what}from {base}",
             f"duration: {float(duration)!r}",
             "operator:" if timeline else "operator: []"]
    lines += [_yaml_entry(e) for e in timeline]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ the checks

@dataclass(frozen=True)
class FuzzLimits:
    """What :func:`find_failures` checks a log against.

    Attributes:
        q_lower, q_upper: joint position limits (rad), in the robot's joint order.
        joint_names: the joints, in that order (for the failure's text).
        joint_tolerance: rad beyond a limit before ``joint_limit``.
        flight_force: N; both soles (or their sum) below it is ``flight``.
        flight_after: s; ``flight`` is checked from this time on (the first contacts settle).
        force_threshold: N; the supervisor's "loaded" threshold (a support sole above it
            is loaded for ``loaded_foot_lifted``).
        contact_force: N; a sole above it is in contact for ``zmp_outside``. At the
            supervisor's 50 N a sole that carries 20-50 N is left out of the hull, so a
            ZMP near the inner edge of the other sole counts as outside while the robot
            rocks onto that sole; 5 N counts only a ZMP outside every sole that touches.
        lift_tolerance: m a loaded support sole may rise before ``loaded_foot_lifted``.
        zmp_tolerance: m the ZMP may lie outside the contact soles' hull before ``zmp_outside``.
        min_waist_height: m, the scenario's fall criterion (``fall.min_waist_height``).
        max_tilt_deg: deg, the scenario's fall criterion (``fall.max_tilt_deg``).
    """
    q_lower: np.ndarray
    q_upper: np.ndarray
    joint_names: tuple = ()
    joint_tolerance: float = 1e-3
    flight_force: float = 5.0
    flight_after: float = 0.5
    force_threshold: float = 50.0
    contact_force: float = 50.0
    lift_tolerance: float = 0.005
    zmp_tolerance: float = 0.005
    min_waist_height: float = 0.45
    max_tilt_deg: float = 30.0


@lru_cache(maxsize=None)
def _model_joint_limits(robot: str) -> tuple[np.ndarray, np.ndarray]:
    from systems.humanoid_model import joint_position_limits, make_reference_plant
    lower, upper = joint_position_limits(make_reference_plant(robot_description(robot)))
    lower.setflags(write=False)
    upper.setflags(write=False)
    return lower, upper


def model_limits(robot: str = "humanoid", **overrides) -> FuzzLimits:
    """:class:`FuzzLimits` with ``robot``'s joint position limits (parsed once from its
    model by pydrake) and the default thresholds, any of them overridden by keyword."""
    lower, upper = _model_joint_limits(robot)
    names = robot_description(robot).joint_names
    return FuzzLimits(**{"q_lower": lower, "q_upper": upper, "joint_names": names, **overrides})


@dataclass
class Failure:
    """One failure cause found in a log: its first time ``t`` (s) and what was seen."""
    cause: str
    t: float
    detail: str


def rotation_matrices(rpy: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of (N, 3) roll-pitch-yaw angles (rad), Drake's
    convention R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (np.asarray(rpy, float)[:, k] for k in range(3))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
                     np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
                     np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def sole_corners_in_world(polygon: np.ndarray, p: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """(N, K, 3) world positions (m) of a sole's polygon corners ``polygon`` ((K, 2), in
    its sole frame) for sole poses ``p`` (N, 3) and ``rpy`` (N, 3)."""
    corners = np.c_[polygon, np.zeros(len(polygon))]                 # (K, 3) in the sole frame
    return np.asarray(p, float)[:, None, :] + np.einsum("nij,kj->nki", rotation_matrices(rpy), corners)


def distance_outside(point: np.ndarray, polygon: np.ndarray) -> float:
    """Euclidean distance (m) from a 2-D ``point`` to a convex counter-clockwise
    ``polygon`` (K, 2); 0 inside or on it."""
    n = len(polygon)
    edges = [(polygon[i], polygon[(i + 1) % n]) for i in range(n)]
    if all((b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]) >= 0 for a, b in edges):
        return 0.0
    best = math.inf
    for a, b in edges:
        ab = b - a
        s = float(np.clip((point - a) @ ab / max(ab @ ab, 1e-18), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(point - (a + s * ab))))
    return best


def _support_feet(state: str) -> tuple[str, ...]:
    """The feet the supervisor treats as support in ``state``."""
    return {"LS": ("left",), "RS": ("right",)}.get(state, ("left", "right"))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of the True runs of a boolean array."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return list(zip(edges[::2], edges[1::2]))


def sole_polygon(log: dict, side: str) -> np.ndarray:
    """``side``'s sole polygon ((K, 2) m in its sole frame) as the log names it
    (``sole_polygon_l``/``_r``); a log without those keys is the project's model's."""
    key = "sole_polygon_l" if side == "left" else "sole_polygon_r"
    return np.asarray(log[key], float) if key in log else ROBOTS["humanoid"].sole_corners(side)


def _at(log, k: int) -> str:
    state = log["support_state"][k] if "support_state" in log else "?"
    return f"{state}, fz_l {log['fz_l'][k]:.0f} N, fz_r {log['fz_r'][k]:.0f} N"


def find_failures(log: dict, *, limits: FuzzLimits, fell: bool = False, fall_reason: str = "") -> list[Failure]:
    """The failures in one log (a dict of arrays as ``simulate`` returns or ``load_log``
    reads), at most one per cause (its first occurrence), in :data:`CAUSES` order.

    * ``fell``: ``fell`` (simulate's flag), or the waist below ``limits.min_waist_height``
      or tilted beyond ``limits.max_tilt_deg`` at any sample.
    * ``nan``: a NaN in any float signal, except the measured ZMP when neither sole, or
      both together, carry ``flight_force`` (no foot on the ground: that is ``flight``;
      FootSensors' ZMP is NaN when the total normal force is below 1 N, which a contact
      between the feet, equal and opposite on the two sole wrenches, also gives).
    * ``flight``: both sole forces, or their sum, below ``flight_force`` at a sample after
      ``flight_after``.
    * ``loaded_foot_lifted``: a foot that the supervisor says is a support foot
      (``support_state``: both in CS, LBS, RBS; the left in LS, the right in RS), and that
      has carried more than ``force_threshold`` in that support interval, whose sole's
      lowest corner rises more than ``lift_tolerance`` above its lowest height since it
      was loaded. The interval ends when the foot stops being a support foot (a lift
      after LBS -> LS is therefore never counted) and while a capture step runs
      (``capture_step_state`` phase not 0: the stabilizer, not the supervisor, then owns
      the feet). The lowest corner, not the sole origin: a loaded sole rolling onto its
      edge is not lifted (``zmp_outside`` or ``fell`` tell that story).
    * ``zmp_outside``: the measured ZMP farther than ``zmp_tolerance`` outside the convex
      hull of the soles carrying more than ``contact_force`` (their polygons from
      :func:`sole_polygon` at the logged ``p_*_sole``, ``rpy_*_sole``, projected on the ground).
    * ``joint_limit``: ``q_joints`` beyond ``[q_lower, q_upper]`` by more than ``joint_tolerance``.
    """
    t = np.asarray(log["t"], float)
    fz = {"left": np.asarray(log["fz_l"], float), "right": np.asarray(log["fz_r"], float)}
    zmp = np.asarray(log["zmp"], float)
    found: dict[str, Failure] = {}

    def add(cause: str, k: int, detail: str) -> None:
        if cause not in found:
            found[cause] = Failure(cause, float(t[k]) if len(t) else 0.0, detail)

    # fell
    if "p_waist" in log and len(t):
        height = np.asarray(log["p_waist"], float)[:, 2]
        rpy = np.asarray(log["rpy_waist"], float)
        tilt = np.degrees(np.arccos(np.clip(np.cos(rpy[:, 0]) * np.cos(rpy[:, 1]), -1.0, 1.0)))
        bad = np.flatnonzero((height < limits.min_waist_height) | (tilt > limits.max_tilt_deg))
        if bad.size:
            k = int(bad[0])
            add("fell", k, f"waist {height[k]:.3f} m high, tilted {tilt[k]:.1f} deg ({_at(log, k)})")
    if fell and "fell" not in found:
        add("fell", len(t) - 1, fall_reason or "simulate reported a fall")

    # nan
    unloaded = ((fz["left"] < limits.flight_force) & (fz["right"] < limits.flight_force)) \
        | (fz["left"] + fz["right"] < limits.flight_force)   # no sole on the ground
    for key, value in log.items():
        a = np.asarray(value)
        if key == "t" or a.dtype.kind != "f" or a.ndim == 0 or len(a) != len(t):
            continue
        rows = np.isnan(a.reshape(len(a), -1)).any(axis=1) if a.size else np.zeros(0, bool)
        if key == "zmp":
            rows &= ~unloaded
        if rows.any():
            add("nan", int(np.flatnonzero(rows)[0]), f"NaN in {key}")

    # flight
    bad = np.flatnonzero(unloaded & (t > limits.flight_after))
    if bad.size:
        k = int(bad[0])
        add("flight", k, f"no sole on the ground ({_at(log, k)})")

    # loaded_foot_lifted
    states = np.asarray(log["support_state"]).astype(str)
    stepping = (np.asarray(log["capture_step_state"])[:, CaptureStepState.column("phase")] != 0) if "capture_step_state" in log \
        else np.zeros(len(t), bool)
    pose = {"left": ("p_l_sole", "rpy_l_sole"), "right": ("p_r_sole", "rpy_r_sole")}
    corners = {side: sole_corners_in_world(sole_polygon(log, side), log[p], log[r])
               for side, (p, r) in pose.items()}
    for side in FEET:
        lowest = corners[side][:, :, 2].min(axis=1)
        support = np.array([side in _support_feet(s) for s in states]) & ~stepping
        for a, b in _runs(support):
            loaded = np.maximum.accumulate(fz[side][a:b] > limits.force_threshold)
            floor = np.minimum.accumulate(np.where(loaded, lowest[a:b], np.inf))
            bad = np.flatnonzero(loaded & (lowest[a:b] - floor > limits.lift_tolerance))
            if bad.size:
                k = a + int(bad[0])
                add("loaded_foot_lifted", k,
                    f"{side} support sole {1e3 * (lowest[k] - floor[k - a]):.1f} mm above where it was "
                    f"loaded ({_at(log, k)})")
                break

    # zmp_outside
    for k in range(len(t)):
        contact = [s for s in FEET if fz[s][k] > limits.contact_force]
        if not contact or not np.all(np.isfinite(zmp[k])):
            continue
        hull = convex_hull(np.vstack([corners[s][k, :, :2] for s in contact]))
        d = distance_outside(zmp[k], hull)
        if d > limits.zmp_tolerance:
            add("zmp_outside", k, f"ZMP {1e3 * d:.1f} mm outside the {'+'.join(contact)} sole hull "
                                  f"({_at(log, k)})")
            break

    # joint_limit
    q = np.asarray(log["q_joints"], float)
    over = np.maximum(limits.q_lower - limits.joint_tolerance - q, q - limits.q_upper - limits.joint_tolerance)
    bad = np.argwhere(over > 0)
    if bad.size:
        k, j = (int(v) for v in bad[0])
        side = "below" if q[k, j] < limits.q_lower[j] else "above"
        bound = limits.q_lower[j] if side == "below" else limits.q_upper[j]
        name = limits.joint_names[j] if j < len(limits.joint_names) else f"joint {j}"
        add("joint_limit", k, f"{name} {q[k, j]:.4f} rad, {side} its limit {bound:.4f} rad")

    return [found[c] for c in CAUSES if c in found]


def check_log(log: dict, *, limits: FuzzLimits, fell: bool = False) -> list[str]:
    """The failure causes (names from :data:`CAUSES`) found in one log, [] for a clean
    one; ``fell`` is simulate's flag. See :func:`find_failures` for each cause."""
    return [f.cause for f in find_failures(log, limits=limits, fell=fell)]


# ------------------------------------------------------------------ running

@dataclass
class FuzzResult:
    """One fuzzed timeline, run and checked.

    ``causes`` (:data:`CAUSES` names, [] clean) and ``failures`` (each with its first time
    and detail); ``transitions``: (t (s), support state) of the first sample and of every
    change of the supervisor's state; ``wall_time`` (s, building and simulating);
    ``sim_time`` (s simulated: less than ``duration`` after a fall); ``yaml``: the scenario
    that replays it; ``log``: the signals, only with ``run_one(keep_log=True)``."""
    seed: int
    start: str
    duration: float
    timeline: list[dict]
    yaml: str
    causes: list[str]
    failures: list[Failure]
    fell: bool
    fall_reason: str
    wall_time: float
    sim_time: float
    transitions: list[tuple[float, str]]
    log: dict | None = None
    robot: str = "humanoid"

    @property
    def states(self) -> list[str]:
        """The support states visited, in order of first visit."""
        return list(dict.fromkeys(s for _, s in self.transitions))

    @property
    def reached_single_support(self) -> bool:
        return "LS" in self.states or "RS" in self.states

    @property
    def touched_down(self) -> bool:
        """A free foot was put down: LS -> LBS or RS -> RBS (Transitions 5, 8)."""
        pairs = zip(self.transitions, self.transitions[1:])
        return any((a, b) in (("LS", "LBS"), ("RS", "RBS")) for (_, a), (_, b) in pairs)


def state_transitions(log: dict) -> list[tuple[float, str]]:
    """(t (s), support state) of a log's first sample and of every change of state."""
    states = np.asarray(log["support_state"]).astype(str)
    if not len(states):
        return []
    changes = np.r_[0, np.flatnonzero(states[1:] != states[:-1]) + 1]
    return [(round(float(log["t"][k]), 3), str(states[k])) for k in changes]


def active_entries(timeline: list[dict], t: float) -> list[dict]:
    """The segments active at ``t`` (s)."""
    return [e for e in timeline if "start" in e and e["start"] <= t < e["end"]]


def run_one(seed: int, *, start: str = "standing", duration: float = 20.0,
            limits: FuzzLimits | None = None, keep_log: bool = False, robot: str = "humanoid") -> FuzzResult:
    """Builds the scenario ``base: <start's scenario for robot>`` with the random timeline
    of ``seed`` (via ``diagrams.scenario.load_scenario`` of its YAML), simulates it for
    ``duration`` s (stopping at a fall) and checks the log (``limits``: ``robot``'s
    :func:`model_limits` by default). An exception in building or simulating is the
    cause ``error``."""
    from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
    from diagrams.scenario import load_scenario

    limits = model_limits(robot) if limits is None else limits
    timeline = random_timeline(seed, duration=duration, start=start, robot=robot)
    text = scenario_yaml(start, timeline, duration=duration, seed=seed, robot=robot)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"{start}_seed{seed}.yaml"
        path.write_text(text)
        scenario = load_scenario(str(path))
    common = dict(seed=int(seed), start=start, duration=float(duration), timeline=timeline, yaml=text,
                  robot=robot)
    t0 = time.perf_counter()
    try:
        result = simulate(MakeHumanoidDiagram(scenario))
    except Exception as e:  # a crash is a finding too; keep the campaign going
        last = traceback.format_exception_only(type(e), e)[-1].strip()
        return FuzzResult(**common, causes=["error"], failures=[Failure("error", math.nan, last)],
                          fell=False, fall_reason="", wall_time=time.perf_counter() - t0,
                          sim_time=math.nan, transitions=[])
    wall = time.perf_counter() - t0
    failures = find_failures(result.log, limits=limits, fell=result.fell, fall_reason=result.fall_reason)
    t = result.log["t"]
    return FuzzResult(**common, causes=[f.cause for f in failures], failures=failures,
                      fell=result.fell, fall_reason=result.fall_reason, wall_time=wall,
                      sim_time=float(t[-1]) if len(t) else 0.0,
                      transitions=state_transitions(result.log),
                      log=result.log if keep_log else None)


def _run_job(job: tuple) -> FuzzResult:
    seed, start, duration, keep_log, robot = job
    return run_one(seed, start=start, duration=duration, keep_log=keep_log, robot=robot)


def run_campaign(seeds: Iterable[int], *, start: str = "standing", duration: float = 20.0,
                 workers: int | None = None, out_dir: str | os.PathLike = "fuzz_failures",
                 save_logs: bool = False, robot: str = "humanoid",
                 progress: Callable[[FuzzResult], None] | None = None) -> list[FuzzResult]:
    """Runs :func:`run_one` for every seed on ``robot``, in ``workers`` processes (spawned;
    default the machine's cores; 1: in this process), and returns the results by seed.

    Every failing timeline is written to ``<out_dir>/<base>_seed<N>.yaml`` (``base`` the
    start's scenario, :func:`start_scenario`; the file has ``base:`` and ``duration:``, so
    ``foot-teleop simulate`` replays it), and with ``save_logs`` its log beside it as
    ``<base>_seed<N>.npz``. ``progress`` is called with each result as it comes."""
    from diagrams.humanoid_diagram import save_log

    base = start_scenario(start, robot)
    seeds = [int(s) for s in seeds]
    out = Path(out_dir)
    jobs = [(s, start, float(duration), save_logs, robot) for s in seeds]
    workers = (os.cpu_count() or 1) if workers is None else max(1, int(workers))
    results: list[FuzzResult] = []

    def take(r: FuzzResult) -> None:
        if r.causes:
            out.mkdir(parents=True, exist_ok=True)
            (out / f"{base}_seed{r.seed}.yaml").write_text(r.yaml)
            if save_logs and r.log is not None:
                save_log(r.log, str(out / f"{base}_seed{r.seed}.npz"))
        r.log = None
        results.append(r)
        if progress is not None:
            progress(r)

    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            take(_run_job(job))
    else:
        with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=get_context("spawn")) as pool:
            for future in as_completed([pool.submit(_run_job, job) for job in jobs]):
                take(future.result())
    return sorted(results, key=lambda r: r.seed)


def cause_table(results: list[FuzzResult]) -> str:
    """A markdown table of ``results`` by failure cause: cause, count (timelines showing
    it), seeds; a ``clean`` row last."""
    rows = []
    for cause in CAUSES:
        seeds = [r.seed for r in results if cause in r.causes]
        if seeds:
            rows.append((cause, str(len(seeds)), ", ".join(map(str, seeds))))
    clean = [r.seed for r in results if not r.causes]
    rows.append(("clean", str(len(clean)), ", ".join(map(str, clean)) if len(clean) <= 20 else "..."))
    header = ("cause", "count", "seeds")
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    fmt = lambda cells: "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([fmt(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [fmt(r) for r in rows])


def describe(result: FuzzResult) -> str:
    """A few lines on one result: its causes with their time and detail, and the segments
    active at the first failure."""
    base = start_scenario(result.start, result.robot)
    lines = [f"{base} seed {result.seed}: " + (", ".join(result.causes) or "clean")
             + f" ({result.wall_time:.1f} s wall)",
             "  states: " + ", ".join(f"{s} {t:.2f}" for t, s in result.transitions)]
    for f in result.failures:
        lines.append(f"  {f.cause} at t = {f.t:.3f} s: {f.detail}")
    if result.failures and math.isfinite(result.failures[0].t):
        first = min(result.failures, key=lambda f: f.t)
        for e in active_entries(result.timeline, first.t):
            lines.append(f"    active: {e['target']} {e['mode']} {e['lever']} [{e['start']}, {e['end']})")
    return "\n".join(lines)

