"""The remote operator station over LCM: the paper's input-device server on another PC.

:class:`LcmJoystickSource` has the interface of :class:`systems.operator.joystick.TimelineSource`
(``read(t, t_prev) -> SourceReading``), so it plugs into
:class:`systems.operator.input_device.InputDevice`; an operator station publishes the two
joysticks' state with :func:`encode_reading` on ``channel``.

Wire format (57 bytes, little endian; no LCM type generation needed)::

    4 bytes  magic b"FTJ1"
    uint8    return_to_cs (1 = the operator pressed "return to CS" since the last message)
    2 x      int8 target index in TARGETS (-1: no target button), uint8 mode index in
             MODES, 3 x float64 lever deflection (x, y, z in W, nominally [-1, 1])

A message that does not parse is counted in ``bad_messages`` and ignored (the last
good reading stays); lever values are sanitised by the InputDevice as for any source.
If no message has arrived for ``stale_after`` s of simulated time, both levers read
zero: a lost link stops the robot's target points rather than leaving them moving.
"""
from __future__ import annotations

import struct

from systems.operator.joystick import MODES, TARGETS, Joystick, SourceReading

MAGIC = b"FTJ1"
_FORMAT = "<4sB" + "bB3d" * 2
MESSAGE_SIZE = struct.calcsize(_FORMAT)  # 57
DEFAULT_CHANNEL = "FOOT_TELEOP_JOYSTICK"


def encode_reading(reading: SourceReading) -> bytes:
    """The message for ``reading`` (what an operator station publishes)."""
    fields = [MAGIC, 1 if reading.return_to_cs else 0]
    for stick in reading.joysticks:
        if stick.target not in TARGETS + ("",):
            raise ValueError(f"target: {stick.target!r} is not one of {', '.join(TARGETS)} (or '')")
        if stick.mode not in MODES:
            raise ValueError(f"mode: {stick.mode!r} is not one of {', '.join(MODES)}")
        fields += [TARGETS.index(stick.target) if stick.target else -1, MODES.index(stick.mode),
                   *(float(x) for x in stick.lever)]
    return struct.pack(_FORMAT, *fields)


def decode_reading(message: bytes) -> SourceReading:
    """The reading in ``message``; ValueError naming what is wrong if it is not one."""
    if len(message) != MESSAGE_SIZE:
        raise ValueError(f"message: {len(message)} bytes, expected {MESSAGE_SIZE}")
    magic, return_to_cs, *rest = struct.unpack(_FORMAT, message)
    if magic != MAGIC:
        raise ValueError(f"message: magic {magic!r}, expected {MAGIC!r}")
    sticks = []
    for k in range(2):
        target, mode, *lever = rest[5 * k:5 * k + 5]
        if not -1 <= target < len(TARGETS):
            raise ValueError(f"joystick {k} target index {target} is not in -1..{len(TARGETS) - 1}")
        if not 0 <= mode < len(MODES):
            raise ValueError(f"joystick {k} mode index {mode} is not in 0..{len(MODES) - 1}")
        sticks.append(Joystick(target=TARGETS[target] if target >= 0 else "", mode=MODES[mode],
                               lever=tuple(lever)))
    return SourceReading(joysticks=tuple(sticks), return_to_cs=bool(return_to_cs))


class LcmJoystickSource:
    """Joystick readings received over LCM (``lcm``: a pydrake DrakeLcm)."""

    def __init__(self, lcm, channel: str = DEFAULT_CHANNEL, *, stale_after: float = 0.5):
        if not stale_after > 0:
            raise ValueError(f"stale_after: must be a positive time in s, got {stale_after!r}")
        self._lcm = lcm
        self._stale_after = float(stale_after)
        self._latest: SourceReading | None = None
        self._return_pending = False
        self._t_latest = -float("inf")
        self._fresh = False
        self.bad_messages = 0
        self.channel = channel
        lcm.Subscribe(channel, self._on_message)

    def _on_message(self, message: bytes) -> None:
        try:
            reading = decode_reading(bytes(message))
        except ValueError:
            self.bad_messages += 1
            return
        self._latest = reading
        self._return_pending |= reading.return_to_cs
        self._fresh = True

    def read(self, t: float, t_prev: float | None = None) -> SourceReading:
        self._lcm.HandleSubscriptions(0)
        if self._fresh:
            self._t_latest, self._fresh = t, False
        return_to_cs, self._return_pending = self._return_pending, False
        if self._latest is None or t - self._t_latest > self._stale_after:
            return SourceReading(return_to_cs=return_to_cs)
        return SourceReading(joysticks=self._latest.joysticks, return_to_cs=return_to_cs)
