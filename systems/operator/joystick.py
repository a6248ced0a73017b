"""Operator side of the teleoperation system, in plain Python/numpy (no Drake).

The paper's HRP-2 operator station (section IV) has two 3-DOF joysticks. Their
buttons select one of six target points (head, right hand, left hand, torso,
right foot, left foot) and translation or rotation; the lever's three axes then
become that point's linear or angular velocity command. Two target points can
be driven at once, one per joystick.

This module holds

* the shared conventions (:data:`TARGETS`, :data:`MODES`, :data:`EVENTS`, the
  layout of the 36-vector of target twists);
* :class:`OperatorEntry`, one entry of a scenario's ``operator:`` timeline, in a
  form Drake's ``yaml_load_typed`` can fill; :func:`validate_timeline` (raises
  :class:`TimelineError`), :func:`timeline_errors` (lists the problems) and
  :func:`check_timeline` (raises, returns the entries) check a timeline;
* :class:`Joystick` (one joystick's button selection and lever deflection),
  :func:`sanitize_lever` and :func:`twists_from_levers`, the mapping from two
  joysticks to the 36-vector of target twists;
* :class:`TimelineSource`, the scripted operator: ``read(t)`` gives the two
  joysticks and whether ``return_to_cs`` is requested at that tick. It has the
  same small interface (:class:`JoystickSource`) as the live Meshcat source in
  ``systems/operator/meshcat_joystick.py``; ``systems/operator/input_device.py`` turns either into
  Drake output ports.

Twist layout (fixed, shared): target k = ``TARGETS.index(name)`` owns
``twists[6*k : 6*k + 6]``, in Drake's SpatialVelocity order
``[wx, wy, wz, vx, vy, vz]``, expressed in the world frame W (z up), rad/s and
m/s. ``translate`` puts ``lever * max_linear_speed`` into ``v``; ``rotate``
puts ``lever * max_angular_speed`` into ``w``.
"""

# NOTE: no "from __future__ import annotations" here: yaml_load_typed needs the
# OperatorEntry annotations as real types, not strings.

import math
from dataclasses import dataclass, field, fields
from typing import Any, Iterable, Protocol, Sequence

import numpy as np

TARGETS: tuple[str, ...] = (
    "head", "right_hand", "left_hand", "torso", "right_foot", "left_foot")
MODES: tuple[str, ...] = ("translate", "rotate")
EVENTS: tuple[str, ...] = ("return_to_cs",)

NUM_TARGETS = len(TARGETS)
TWIST_SIZE = 6 * NUM_TARGETS  # 36
NUM_JOYSTICKS = 2
LEVER_AXES = 3


def twist_slice(target: str) -> slice:
    """The slice of the 36-vector that holds ``target``'s twist."""
    k = TARGETS.index(target)
    return slice(6 * k, 6 * k + 6)


# --------------------------------------------------------------------------
# The operator timeline (scenario YAML contract).
# --------------------------------------------------------------------------


@dataclass
class OperatorEntry:
    """One entry of a scenario's ``operator:`` list.

    Either a *segment* -- ``start``, ``end`` (s), ``target`` (one of
    :data:`TARGETS`), ``mode`` (one of :data:`MODES`), ``lever`` (3 values in
    [-1, 1]); the lever is held at that deflection on ``start <= t < end`` --
    or an *event* -- ``at`` (s) and ``event`` (one of :data:`EVENTS`), which
    fires once, on the first tick with ``t >= at``.

    Example (the paper's stepping experiment, Fig. 9)::

        operator:
          - {start: 0.0, end: 8.5, target: right_foot, mode: translate, lever: [0.0, 0.0, -0.5]}
          - {start: 12.0, end: 19.0, target: right_foot, mode: translate, lever: [0.0, 0.0, 0.5]}
          - {at: 22.0, event: return_to_cs}

    The field names, types and defaults are a contract: the scenario loader
    fills this dataclass with ``pydrake.common.yaml.yaml_load_typed``.
    """

    start: float | None = None
    end: float | None = None
    target: str = ""
    mode: str = ""
    lever: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    at: float | None = None
    event: str = ""

    @property
    def is_event(self) -> bool:
        return self.at is not None or self.event != ""

    @property
    def is_segment(self) -> bool:
        return not self.is_event


class TimelineError(ValueError):
    """A bad operator timeline. ``errors`` lists every problem found; each
    message starts with ``operator[i].field:``."""

    def __init__(self, errors: Sequence[str]):
        self.errors = list(errors)
        super().__init__("invalid operator timeline:\n  " + "\n  ".join(self.errors))


_FIELD_NAMES = tuple(f.name for f in fields(OperatorEntry))


def _as_entry(i: int, raw: Any, errors: list[str]) -> OperatorEntry | None:
    """Accepts an OperatorEntry or a plain dict (e.g. from yaml.safe_load)."""
    if isinstance(raw, OperatorEntry):
        return raw
    if isinstance(raw, dict):
        unknown = [k for k in raw if k not in _FIELD_NAMES]
        if unknown:
            for k in unknown:
                errors.append(f"operator[{i}].{k}: unknown field; allowed fields are "
                              f"{', '.join(_FIELD_NAMES)}")
            return None
        return OperatorEntry(**raw)
    errors.append(f"operator[{i}]: expected a mapping (OperatorEntry), got {type(raw).__name__}")
    return None


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool)


def _fmt(x: Any) -> str:
    return repr(x)


def _check_time(i: int, name: str, value: Any, errors: list[str]) -> bool:
    if value is None:
        errors.append(f"operator[{i}].{name}: missing")
        return False
    if not _is_number(value) or not math.isfinite(float(value)):
        errors.append(f"operator[{i}].{name}: {_fmt(value)} is not a finite number")
        return False
    if float(value) < 0.0:
        errors.append(f"operator[{i}].{name}: {_fmt(value)} is negative; must be >= 0")
        return False
    return True


def _check_segment(i: int, e: OperatorEntry, errors: list[str]) -> bool:
    n0 = len(errors)
    ok_start = _check_time(i, "start", e.start, errors)
    ok_end = e.end is not None and _is_number(e.end) and math.isfinite(float(e.end))
    if e.end is None:
        errors.append(f"operator[{i}].end: missing")
    elif not ok_end:
        errors.append(f"operator[{i}].end: {_fmt(e.end)} is not a finite number")
    if ok_start and ok_end and not float(e.start) < float(e.end):
        errors.append(f"operator[{i}].end: {_fmt(e.end)} must be greater than "
                      f"start ({_fmt(e.start)})")
    if e.target not in TARGETS:
        errors.append(f"operator[{i}].target: {_fmt(e.target)} is not one of "
                      f"{', '.join(TARGETS)}")
    if e.mode not in MODES:
        errors.append(f"operator[{i}].mode: {_fmt(e.mode)} is not one of {', '.join(MODES)}")
    lever = e.lever
    if not isinstance(lever, (list, tuple, np.ndarray)) or len(lever) != LEVER_AXES:
        errors.append(f"operator[{i}].lever: {_fmt(lever)} must be a list of "
                      f"{LEVER_AXES} numbers in [-1, 1]")
    else:
        for j, x in enumerate(lever):
            if not _is_number(x) or not math.isfinite(float(x)):
                errors.append(f"operator[{i}].lever[{j}]: {_fmt(x)} is not a finite number")
            elif abs(float(x)) > 1.0:
                errors.append(f"operator[{i}].lever[{j}]: {_fmt(x)} is outside [-1, 1]")
    return len(errors) == n0


def _check_event(i: int, e: OperatorEntry, errors: list[str]) -> bool:
    n0 = len(errors)
    _check_time(i, "at", e.at, errors)
    if e.event not in EVENTS:
        errors.append(f"operator[{i}].event: {_fmt(e.event)} is not one of {', '.join(EVENTS)}")
    # An entry is either a segment or an event, never both.
    for name in ("start", "end"):
        if getattr(e, name) is not None:
            errors.append(f"operator[{i}].{name}: not allowed on an event entry "
                          f"(an entry is either a segment or an event)")
    for name in ("target", "mode"):
        if getattr(e, name) != "":
            errors.append(f"operator[{i}].{name}: not allowed on an event entry "
                          f"(an entry is either a segment or an event)")
    try:
        lever_is_default = [float(x) for x in e.lever] == [0.0, 0.0, 0.0]
    except (TypeError, ValueError):
        lever_is_default = False
    if not lever_is_default:
        errors.append(f"operator[{i}].lever: not allowed on an event entry "
                      f"(an entry is either a segment or an event)")
    return len(errors) == n0


def _check_overlaps(segments: list[tuple[int, OperatorEntry]], errors: list[str]) -> None:
    """Segments are half-open [start, end): one may start where another ends."""
    # Same target: any overlap is an error.
    for a in range(len(segments)):
        ia, ea = segments[a]
        for b in range(a + 1, len(segments)):
            ib, eb = segments[b]
            if ea.target == eb.target and ea.start < eb.end and eb.start < ea.end:
                errors.append(
                    f"operator[{ib}].start: segment [{eb.start}, {eb.end}) on target "
                    f"{eb.target!r} overlaps operator[{ia}] [{ea.start}, {ea.end}) on the "
                    f"same target; one target can be driven by one joystick at a time")
    # At most NUM_JOYSTICKS active at once. The number of active segments only
    # rises at a start time, so checking every start suffices.
    for ib, eb in segments:
        active = [ia for ia, ea in segments if ea.start <= eb.start < ea.end]
        if len(active) > NUM_JOYSTICKS:
            idx = ", ".join(f"operator[{k}]" for k in active)
            errors.append(
                f"operator[{ib}].start: at t={eb.start} {len(active)} segments are active "
                f"({idx}); at most {NUM_JOYSTICKS} (one per joystick) may overlap")
            break


def timeline_errors(entries: Iterable[Any]) -> list[str]:
    """Returns every problem in an operator timeline (empty list: valid).

    ``entries`` are :class:`OperatorEntry` objects (or plain dicts with the
    same keys). Each message starts with ``operator[i].field:``, e.g.
    ``operator[1].target: 'rigth_foot' is not one of head, right_hand, ...``.
    """
    errors: list[str] = []
    if entries is None:
        return errors
    if isinstance(entries, (str, bytes, dict)) or not isinstance(entries, Iterable):
        return [f"operator: expected a list of entries, got {type(entries).__name__}"]
    good_segments: list[tuple[int, OperatorEntry]] = []
    for i, raw in enumerate(entries):
        e = _as_entry(i, raw, errors)
        if e is None:
            continue
        if e.is_event:
            _check_event(i, e, errors)
        elif _check_segment(i, e, errors):
            good_segments.append((i, e))
    _check_overlaps(good_segments, errors)
    return errors


def validate_timeline(entries: Iterable[Any]) -> list[str]:
    """Checks an operator timeline; raises if it has any problem.

    Returns:
        The (empty) list of problems, so ``not validate_timeline(x)`` holds
        for a valid timeline. Use :func:`timeline_errors` to collect the
        problems without raising.

    Raises:
        TimelineError: (a ValueError) whose message lists every problem, each
            as ``operator[i].field: ...``; ``.errors`` holds them as a list.
    """
    errors = timeline_errors(entries)
    if errors:
        raise TimelineError(errors)
    return errors


def check_timeline(entries: Iterable[Any]) -> list[OperatorEntry]:
    """Validates ``entries`` and returns them as OperatorEntry objects.

    Raises:
        TimelineError: listing every problem (see :func:`timeline_errors`).
    """
    validate_timeline(entries)
    if entries is None:
        return []
    return [e if isinstance(e, OperatorEntry) else OperatorEntry(**e) for e in entries]


# --------------------------------------------------------------------------
# Joysticks -> target twists.
# --------------------------------------------------------------------------


@dataclass
class Joystick:
    """One 3-DOF joystick: its button selection and its lever deflection.

    ``target`` is one of :data:`TARGETS`, or ``""`` when no target button is
    selected (the lever then commands nothing). ``mode`` is one of
    :data:`MODES`. ``lever`` is the raw 3-axis deflection, nominally in
    [-1, 1] along world x, y, z (it is sanitised by :func:`sanitize_lever`
    before use, so a source may pass on whatever its hardware reports).
    """

    target: str = ""
    mode: str = "translate"
    lever: Sequence[float] = (0.0, 0.0, 0.0)


@dataclass
class SourceReading:
    """What a joystick source reports at one tick."""

    joysticks: tuple[Joystick, Joystick] = field(
        default_factory=lambda: (Joystick(), Joystick()))
    return_to_cs: bool = False


class JoystickSource(Protocol):
    """The interface :class:`~systems.operator.input_device.InputDevice` reads.

    ``read(t, t_prev)`` is called once per tick; ``t_prev`` is the time of the
    previous tick (``None`` or ``-inf`` on the first one). Sources that fire
    events on time crossings fire those with ``t_prev < at <= t``.
    """

    def read(self, t: float, t_prev: float | None = None) -> SourceReading: ...


def sanitize_lever(lever: Any) -> tuple[np.ndarray, int]:
    """Returns ``(clean, n_bad)``: the lever as 3 finite values in [-1, 1].

    NaN and +-inf components become 0; finite components outside [-1, 1] are
    clamped to +-1; a missing lever or one of the wrong size becomes all zeros
    (3 bad values). ``n_bad`` counts the components that were changed.
    """
    try:
        x = np.asarray(lever, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return np.zeros(LEVER_AXES), LEVER_AXES
    if x.shape != (LEVER_AXES,):
        return np.zeros(LEVER_AXES), LEVER_AXES
    raw = x.tolist()  # plain floats: numpy's ufuncs cost microseconds on 3 values
    clean = [min(max(v, -1.0), 1.0) if math.isfinite(v) else 0.0 for v in raw]
    return np.array(clean), sum(c != v for c, v in zip(clean, raw))


@dataclass
class LeverMapping:
    """Result of :func:`twists_from_levers`."""

    twists: np.ndarray   # (36,) target twists, see module docstring
    levers: np.ndarray   # (6,) the two sanitised levers, [left xyz, right xyz]
    bad_count: int       # number of lever components zeroed or clamped


def twists_from_levers(joysticks: Sequence[Joystick], max_linear_speed: float,
                       max_angular_speed: float) -> LeverMapping:
    """Maps the two joysticks to the 36-vector of target twists.

    Each joystick writes ``lever * max_linear_speed`` into its target's
    ``[vx, vy, vz]`` (``translate``) or ``lever * max_angular_speed`` into its
    ``[wx, wy, wz]`` (``rotate``). If both joysticks drive the same target in
    the same mode, their commands add and each component is clipped to the
    maximum speed. Levers are sanitised first (:func:`sanitize_lever`).

    Raises:
        ValueError: a joystick names an unknown target or mode, or there are
            not exactly two joysticks.
    """
    if len(joysticks) != NUM_JOYSTICKS:
        raise ValueError(f"expected {NUM_JOYSTICKS} joysticks, got {len(joysticks)}")
    twists = np.zeros(TWIST_SIZE)
    levers = np.zeros(NUM_JOYSTICKS * LEVER_AXES)
    bad = 0
    for j, js in enumerate(joysticks):
        clean, n_bad = sanitize_lever(js.lever)
        bad += n_bad
        levers[LEVER_AXES * j: LEVER_AXES * (j + 1)] = clean
        if js.target == "":
            continue
        if js.target not in TARGETS:
            raise ValueError(f"joystick {j}: target {js.target!r} is not one of "
                             f"{', '.join(TARGETS)}")
        if js.mode not in MODES:
            raise ValueError(f"joystick {j}: mode {js.mode!r} is not one of {', '.join(MODES)}")
        base = 6 * TARGETS.index(js.target)
        if js.mode == "translate":
            start, vmax = base + 3, max_linear_speed
        else:
            start, vmax = base, max_angular_speed
        for k, c in enumerate(clean.tolist()):
            twists[start + k] = min(max(twists[start + k] + c * vmax, -vmax), vmax)
    return LeverMapping(twists=twists, levers=levers, bad_count=bad)


# --------------------------------------------------------------------------
# The scripted operator.
# --------------------------------------------------------------------------


class TimelineSource:
    """The scripted operator: plays an ``operator:`` timeline.

    Segments are assigned to the two joysticks once, at construction, in
    order of start time: each goes to the lowest-numbered joystick that is
    free at its start (joystick 0 = "left", 1 = "right"). A segment holds its
    joystick's target, mode and lever on ``start <= t < end``; outside every
    segment a joystick has no target and a zero lever.

    ``read(t, t_prev)`` requests ``return_to_cs`` when an event's ``at`` lies
    in ``(t_prev, t]``, so each event fires on exactly one tick. If ``t_prev``
    is not given, the time of this source's previous ``read`` is used
    (``-inf`` before the first), which is right for a single forward pass;
    :class:`~systems.operator.input_device.InputDevice` passes ``t_prev`` from its
    Context so that re-running a simulation from a fresh Context repeats it.

    Raises:
        TimelineError: the timeline is invalid (see :func:`timeline_errors`).
    """

    def __init__(self, entries: Iterable[Any] | None):
        self.entries = check_timeline(entries if entries is not None else [])
        segments = sorted(
            ((i, e) for i, e in enumerate(self.entries) if e.is_segment),
            key=lambda ie: (float(ie[1].start), ie[0]))
        self._segments: list[tuple[int, OperatorEntry]] = []  # (joystick, entry)
        busy_until = [-math.inf] * NUM_JOYSTICKS
        for _, e in segments:
            j = next(k for k in range(NUM_JOYSTICKS) if busy_until[k] <= e.start)
            busy_until[j] = float(e.end)
            self._segments.append((j, e))
        self._events = sorted(
            (float(e.at), e.event) for e in self.entries if e.is_event)
        self._last_t: float = -math.inf

    @property
    def segments(self) -> list[tuple[int, OperatorEntry]]:
        """(joystick index, entry) for every segment, by start time."""
        return list(self._segments)

    @property
    def events(self) -> list[tuple[float, str]]:
        return list(self._events)

    def joysticks_at(self, t: float) -> tuple[Joystick, Joystick]:
        sticks = [Joystick(), Joystick()]
        for j, e in self._segments:
            if e.start <= t < e.end:
                sticks[j] = Joystick(target=e.target, mode=e.mode,
                                     lever=tuple(float(x) for x in e.lever))
        return sticks[0], sticks[1]

    def events_between(self, t_prev: float, t: float) -> list[str]:
        """Events with ``t_prev < at <= t``."""
        return [name for at, name in self._events if t_prev < at <= t]

    def read(self, t: float, t_prev: float | None = None) -> SourceReading:
        if t_prev is None:
            t_prev = self._last_t
        self._last_t = t
        fired = self.events_between(t_prev, t)
        return SourceReading(joysticks=self.joysticks_at(t),
                             return_to_cs="return_to_cs" in fired)

    def reset(self) -> None:
        """Forgets the previous read time (only matters without ``t_prev``)."""
        self._last_t = -math.inf
