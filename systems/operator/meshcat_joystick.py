"""The live operator: keyboard and gamepad through Drake's Meshcat.

:class:`MeshcatJoystickSource` has the same interface as
:class:`systems.operator.joystick.TimelineSource` (``read(t, t_prev) ->
SourceReading``), so it plugs into :class:`systems.operator.input_device.InputDevice`.
It models the paper's two 3-DOF joysticks: joystick 0 ("left") and joystick 1
("right") each have a selected target, a mode (translate/rotate) and a 3-axis
lever.

Gamepad (used for the levers whenever the browser reports one; the browser
only reports a gamepad after a button is pressed in the Meshcat window), W3C
"standard" mapping, https://w3c.github.io/gamepad/#remapping:

============================  ===============================================
left stick (axes 0, 1)        left lever x (forward/back), y (left/right)
left trigger (button 6)       left lever z magnitude; +z, or -z while the
                              left bumper (button 4) is held
right stick (axes 2, 3)       right lever x (forward/back), y (left/right)
right trigger (button 7)      right lever z magnitude; +z, or -z while the
                              right bumper (button 5) is held
D-pad left / right (14, 15)   left joystick: previous / next target
D-pad up (12)                 left joystick: toggle translate / rotate
X / B (buttons 2, 1)          right joystick: previous / next target
Y (button 3)                  right joystick: toggle translate / rotate
Start (button 9)              Return to CS
============================  ===============================================

Stick axes are mapped so that pushing a stick forward (away from the
operator) gives +x and pushing it left gives +y, matching the world frame
(x forward, y left, z up) seen from behind the robot: ``lever_x = -axis_y``,
``lever_y = -axis_x``. A dead zone of ``deadzone`` (default 0.1) is removed
from each stick axis and the rest rescaled to [-1, 1]. Buttons act on the
press (rising edge, value > 0.5).

Keyboard (always available; Meshcat buttons, each also clickable in the
Meshcat GUI). Meshcat reports *clicks* (key presses), not held keys, so a
lever axis is set incrementally: each press nudges it by ``nudge`` (default
0.25, i.e. four presses to full deflection) and it stays there until changed
or stopped. Keyboard nudges only act while no gamepad is connected.

==========================  ================================================
key                         action
==========================  ================================================
1 2 3 4 5 6                 left joystick target: head, right_hand,
                            left_hand, torso, right_foot, left_foot
T                           left joystick: toggle translate / rotate
W / S                       left lever x +/-  (forward / back)
A / D                       left lever y +/-  (left / right)
E / Q                       left lever z +/-  (up / down)
7 8 9 0 - =                 right joystick target (same order as 1-6)
Y                           right joystick: toggle translate / rotate
I / K                       right lever x +/-
J / L                       right lever y +/-
O / U                       right lever z +/-
Space                       Stop: both levers to zero
C                           Return to CS
==========================  ================================================

Selecting a target or changing the mode zeroes that joystick's lever, so a
deflection is never carried over to another target point. Defaults at
start: left joystick on ``right_foot``, right joystick on ``right_hand``,
both ``translate``, levers zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from systems.operator.joystick import (
    LEVER_AXES,
    MODES,
    NUM_JOYSTICKS,
    TARGETS,
    Joystick,
    SourceReading,
)

# Standard-mapping gamepad indices.
_AX_LX, _AX_LY, _AX_RX, _AX_RY = 0, 1, 2, 3
_BTN_B, _BTN_X, _BTN_Y = 1, 2, 3
_BTN_LB, _BTN_RB, _BTN_LT, _BTN_RT = 4, 5, 6, 7
_BTN_START = 9
_BTN_DPAD_UP, _BTN_DPAD_LEFT, _BTN_DPAD_RIGHT = 12, 14, 15


@dataclass(frozen=True)
class KeyBinding:
    """One Meshcat button: its GUI label, keycode and action."""

    name: str
    keycode: str
    action: str           # "select", "toggle_mode", "nudge", "stop", "return_to_cs"
    joystick: int = -1
    target: str = ""
    axis: int = -1
    sign: float = 0.0


def _make_keymap(prefix: str) -> tuple[KeyBinding, ...]:
    side = ("L", "R")
    target_keys = (("Digit1", "Digit2", "Digit3", "Digit4", "Digit5", "Digit6"),
                   ("Digit7", "Digit8", "Digit9", "Digit0", "Minus", "Equal"))
    mode_keys = ("KeyT", "KeyY")
    # (axis, sign, keycode) per joystick
    nudge_keys = (
        ((0, +1, "KeyW"), (0, -1, "KeyS"), (1, +1, "KeyA"), (1, -1, "KeyD"),
         (2, +1, "KeyE"), (2, -1, "KeyQ")),
        ((0, +1, "KeyI"), (0, -1, "KeyK"), (1, +1, "KeyJ"), (1, -1, "KeyL"),
         (2, +1, "KeyO"), (2, -1, "KeyU")),
    )
    keys: list[KeyBinding] = []
    for j in range(NUM_JOYSTICKS):
        for target, code in zip(TARGETS, target_keys[j]):
            keys.append(KeyBinding(f"{prefix}{side[j]}: {target} [{_label(code)}]", code,
                                   "select", joystick=j, target=target))
        keys.append(KeyBinding(f"{prefix}{side[j]}: translate/rotate [{_label(mode_keys[j])}]",
                               mode_keys[j], "toggle_mode", joystick=j))
        for axis, sign, code in nudge_keys[j]:
            keys.append(KeyBinding(
                f"{prefix}{side[j]}: {'xyz'[axis]}{'+' if sign > 0 else '-'} [{_label(code)}]",
                code, "nudge", joystick=j, axis=axis, sign=float(sign)))
    keys.append(KeyBinding(f"{prefix}Stop [Space]", "Space", "stop"))
    keys.append(KeyBinding(f"{prefix}Return to CS [C]", "KeyC", "return_to_cs"))
    return tuple(keys)


def _label(code: str) -> str:
    for p in ("Key", "Digit"):
        if code.startswith(p):
            return code[len(p):]
    return {"Minus": "-", "Equal": "="}.get(code, code)


def _deadzone(x: float, dz: float) -> float:
    if not np.isfinite(x):
        return x  # passed on; InputDevice zeroes and counts it
    if abs(x) <= dz:
        return 0.0
    return float(np.sign(x) * (abs(x) - dz) / (1.0 - dz))


class MeshcatJoystickSource:
    """Live joysticks from the browser connected to ``meshcat``.

    See the module docstring for the gamepad mapping and the keymap.

    Args:
        meshcat: a ``pydrake.geometry.Meshcat``.
        nudge: lever change per key press, in (0, 1].
        deadzone: gamepad stick dead zone, in [0, 1).
        initial_targets: the two joysticks' targets at start ("" = none).
        button_prefix: prefix of the Meshcat button labels (to keep them
            unique if several sources share one Meshcat).

    Call :meth:`close` to remove the buttons from the Meshcat GUI.
    """

    def __init__(self, meshcat, nudge: float = 0.25, deadzone: float = 0.1,
                 initial_targets: tuple[str, str] = ("right_foot", "right_hand"),
                 button_prefix: str = ""):
        if not 0.0 < nudge <= 1.0:
            raise ValueError(f"nudge must be in (0, 1], got {nudge!r}")
        if not 0.0 <= deadzone < 1.0:
            raise ValueError(f"deadzone must be in [0, 1), got {deadzone!r}")
        if len(initial_targets) != NUM_JOYSTICKS or any(
                t not in TARGETS and t != "" for t in initial_targets):
            raise ValueError(f"initial_targets must be two of {', '.join(TARGETS)} "
                             f"(or ''), got {initial_targets!r}")
        self._meshcat = meshcat
        self._nudge = float(nudge)
        self._deadzone = float(deadzone)
        self._targets = list(initial_targets)
        self._modes = [MODES[0]] * NUM_JOYSTICKS
        self._key_levers = np.zeros((NUM_JOYSTICKS, LEVER_AXES))
        self._keymap = _make_keymap(button_prefix)
        self._clicks: dict[str, int] = {}
        for kb in self._keymap:
            meshcat.AddButton(kb.name, kb.keycode)
            self._clicks[kb.name] = meshcat.GetButtonClicks(kb.name)
        self._prev_buttons: list[float] = []
        self._closed = False

    # -- interface -----------------------------------------------------------

    @property
    def keymap(self) -> tuple[KeyBinding, ...]:
        return self._keymap

    def button_name(self, keycode: str) -> str:
        """The Meshcat button label bound to a javascript ``keycode``."""
        for kb in self._keymap:
            if kb.keycode == keycode:
                return kb.name
        raise KeyError(keycode)

    def gamepad_connected(self) -> bool:
        return self._meshcat.GetGamepad().index is not None

    def read(self, t: float = 0.0, t_prev: float | None = None) -> SourceReading:
        """Polls the keys and gamepad (``t``, ``t_prev`` are not used)."""
        if self._closed:
            raise RuntimeError("MeshcatJoystickSource.read() after close()")
        return_to_cs = False
        gamepad = self._meshcat.GetGamepad()
        use_gamepad = gamepad.index is not None

        for kb in self._keymap:
            n = self._meshcat.GetButtonClicks(kb.name)
            presses = n - self._clicks[kb.name]
            self._clicks[kb.name] = n
            if presses <= 0:
                continue
            if kb.action == "select":
                self._select(kb.joystick, kb.target)
            elif kb.action == "toggle_mode":
                for _ in range(presses):
                    self._toggle_mode(kb.joystick)
            elif kb.action == "nudge":
                if not use_gamepad:
                    lv = self._key_levers[kb.joystick]
                    lv[kb.axis] = float(np.clip(
                        lv[kb.axis] + kb.sign * self._nudge * presses, -1.0, 1.0))
            elif kb.action == "stop":
                self._key_levers[:] = 0.0
            elif kb.action == "return_to_cs":
                return_to_cs = True

        if use_gamepad:
            levers, rtc = self._read_gamepad(gamepad)
            return_to_cs = return_to_cs or rtc
        else:
            self._prev_buttons = []
            levers = self._key_levers.copy()

        sticks = tuple(Joystick(target=self._targets[j], mode=self._modes[j],
                                lever=tuple(float(x) for x in levers[j]))
                       for j in range(NUM_JOYSTICKS))
        return SourceReading(joysticks=sticks, return_to_cs=return_to_cs)

    def close(self) -> None:
        """Removes this source's buttons from the Meshcat GUI."""
        if self._closed:
            return
        for kb in self._keymap:
            self._meshcat.DeleteButton(kb.name, strict=False)
        self._closed = True

    # -- helpers -------------------------------------------------------------

    def _select(self, j: int, target: str) -> None:
        self._targets[j] = target
        self._key_levers[j] = 0.0

    def _toggle_mode(self, j: int) -> None:
        self._modes[j] = MODES[(MODES.index(self._modes[j]) + 1) % len(MODES)]
        self._key_levers[j] = 0.0

    def _cycle_target(self, j: int, step: int) -> None:
        k = TARGETS.index(self._targets[j]) if self._targets[j] in TARGETS else -1
        self._select(j, TARGETS[(k + step) % len(TARGETS)])

    def _read_gamepad(self, gamepad) -> tuple[np.ndarray, bool]:
        axes = list(gamepad.axes)
        buttons = list(gamepad.button_values)

        def ax(i: int) -> float:
            return _deadzone(float(axes[i]), self._deadzone) if i < len(axes) else 0.0

        def btn(i: int) -> float:
            return float(buttons[i]) if i < len(buttons) else 0.0

        def pressed(i: int) -> bool:
            prev = self._prev_buttons[i] if i < len(self._prev_buttons) else 0.0
            return btn(i) > 0.5 and not prev > 0.5

        rtc = False
        if pressed(_BTN_DPAD_LEFT):
            self._cycle_target(0, -1)
        if pressed(_BTN_DPAD_RIGHT):
            self._cycle_target(0, +1)
        if pressed(_BTN_DPAD_UP):
            self._toggle_mode(0)
        if pressed(_BTN_X):
            self._cycle_target(1, -1)
        if pressed(_BTN_B):
            self._cycle_target(1, +1)
        if pressed(_BTN_Y):
            self._toggle_mode(1)
        if pressed(_BTN_START):
            rtc = True
        self._prev_buttons = buttons

        z_left = btn(_BTN_LT) * (-1.0 if btn(_BTN_LB) > 0.5 else 1.0)
        z_right = btn(_BTN_RT) * (-1.0 if btn(_BTN_RB) > 0.5 else 1.0)
        levers = np.array([
            [-ax(_AX_LY), -ax(_AX_LX), z_left],
            [-ax(_AX_RY), -ax(_AX_RX), z_right],
        ])
        return levers, rtc
