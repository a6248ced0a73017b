"""Tests of the InputDevice LeafSystem and the Meshcat joystick source."""

import math
import struct

import numpy as np
import pytest
from conftest import make_local_meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from systems.operator.input_device import InputDevice
from systems.operator.joystick import (
    TARGETS,
    Joystick,
    OperatorEntry,
    SourceReading,
    TimelineSource,
)
from systems.operator.meshcat_joystick import MeshcatJoystickSource

H = 0.005
RF_VZ = 6 * TARGETS.index("right_foot") + 5


def _sim(source, **kw):
    dev = InputDevice(source, **kw)
    sim = Simulator(dev)
    sim.Initialize()
    return dev, sim, sim.get_mutable_context()


class _ScriptedSource:
    """Returns a fixed reading on every tick."""

    def __init__(self, reading):
        self.reading = reading
        self.calls = []

    def read(self, t, t_prev=None):
        self.calls.append((t, t_prev))
        return self.reading


# ---------------------------------------------------------------- construction


def test_ports_and_sizes():
    dev = InputDevice(TimelineSource([]))
    sizes = {dev.get_output_port(i).get_name(): dev.get_output_port(i).size()
             for i in range(dev.num_output_ports())}
    assert sizes == {"target_twists": 36, "return_to_cs": 1, "bad_input_count": 1,
                     "lever_raw": 6}
    assert dev.get_target_twists_output_port().get_name() == "target_twists"
    assert dev.get_return_to_cs_output_port().get_name() == "return_to_cs"
    assert dev.get_bad_input_count_output_port().get_name() == "bad_input_count"
    assert dev.get_lever_raw_output_port().get_name() == "lever_raw"
    assert dev.num_input_ports() == 0
    assert dev.GetOutputPort("target_twists") is not None
    for name in ("target_twists", "return_to_cs", "bad_input_count", "lever_raw"):
        assert name in InputDevice.__doc__


@pytest.mark.parametrize("arg", ["max_linear_speed", "max_angular_speed", "filter_cutoff",
                                 "period"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_constructor_validates(arg, value):
    with pytest.raises(ValueError, match=arg):
        InputDevice(TimelineSource([]), **{arg: value})


def test_source_without_read_is_rejected():
    with pytest.raises(ValueError, match="source"):
        InputDevice(object())


def test_no_continuous_state_and_period():
    dev, sim, ctx = _sim(TimelineSource([]))
    assert ctx.num_continuous_states() == 0
    attr = dev.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attr is not None
    assert (attr.period_sec(), attr.offset_sec()) == (H, 0.0)


# ---------------------------------------------------------------- behaviour


def test_step_response_equals_sampled_continuous_filter():
    src = TimelineSource([OperatorEntry(start=0.0, end=10.0, target="right_foot",
                                        mode="translate", lever=[0.0, 0.0, 1.0])])
    dev, sim, ctx = _sim(src)
    port = dev.get_target_twists_output_port()
    assert port.Eval(ctx)[RF_VZ] == 0.0
    for k in range(1, 61):
        t = k * H
        sim.AdvanceTo(t)
        y = port.Eval(ctx)
        expected = 0.05 * (1.0 - math.exp(-200.0 * t))
        assert y[RF_VZ] == pytest.approx(expected, abs=1e-9), k
        others = np.delete(y, RF_VZ)
        assert not others.any()
    assert dev.filter_alpha == pytest.approx(1.0 - math.exp(-200.0 * H))


def test_paper_stepping_timeline_command_and_filter_tail():
    src = TimelineSource([
        OperatorEntry(start=0.0, end=0.1, target="right_foot", mode="translate",
                      lever=[0.0, 0.0, -0.5]),
        OperatorEntry(start=0.2, end=0.3, target="right_foot", mode="translate",
                      lever=[0.0, 0.0, 0.5]),
    ])
    dev, sim, ctx = _sim(src)
    port = dev.get_target_twists_output_port()
    sim.AdvanceTo(0.1)
    assert port.Eval(ctx)[RF_VZ] == pytest.approx(-0.025, abs=1e-9)
    sim.AdvanceTo(0.15)  # after release the filter decays from -0.025
    assert port.Eval(ctx)[RF_VZ] == pytest.approx(-0.025 * math.exp(-200 * 0.05), abs=1e-9)
    sim.AdvanceTo(0.3)
    assert port.Eval(ctx)[RF_VZ] == pytest.approx(0.025, abs=1e-9)
    np.testing.assert_allclose(dev.get_lever_raw_output_port().Eval(ctx),
                               [0, 0, 0.5, 0, 0, 0])


def test_two_joysticks_rotate_and_translate():
    src = _ScriptedSource(SourceReading(joysticks=(
        Joystick("left_foot", "rotate", [0.0, 0.0, 1.0]),
        Joystick("head", "translate", [-1.0, 0.0, 0.0]))))
    dev, sim, ctx = _sim(src, max_linear_speed=0.1, max_angular_speed=0.3)
    sim.AdvanceTo(1.0)  # filter fully settled
    y = dev.get_target_twists_output_port().Eval(ctx)
    expected = np.zeros(36)
    expected[6 * TARGETS.index("left_foot") + 2] = 0.3
    expected[3] = -0.1
    np.testing.assert_allclose(y, expected, atol=1e-12)
    np.testing.assert_array_equal(dev.get_lever_raw_output_port().Eval(ctx),
                                  [0, 0, 1, -1, 0, 0])


def test_bad_input_is_sanitised_and_counted():
    src = _ScriptedSource(SourceReading(joysticks=(
        Joystick("right_foot", "translate", [math.nan, math.inf, 1.7]), Joystick())))
    dev, sim, ctx = _sim(src)
    count = dev.get_bad_input_count_output_port()
    assert count.Eval(ctx)[0] == 0
    sim.AdvanceTo(H)       # one tick processed (t=0)
    np.testing.assert_array_equal(dev.get_lever_raw_output_port().Eval(ctx),
                                  [0.0, 0.0, 1.0, 0, 0, 0])
    assert count.Eval(ctx)[0] == 3
    sim.AdvanceTo(2 * H)   # second tick: counter keeps counting
    assert count.Eval(ctx)[0] == 6
    sim.AdvanceTo(1.0)
    y = dev.get_target_twists_output_port().Eval(ctx)
    assert np.all(np.isfinite(y))
    assert y[RF_VZ] == pytest.approx(0.05, abs=1e-12)  # clamped 1.0 * max speed
    assert y[RF_VZ - 2] == 0.0 and y[RF_VZ - 1] == 0.0  # NaN / inf axes zeroed


def test_return_to_cs_is_one_for_exactly_one_tick():
    src = TimelineSource([OperatorEntry(at=0.0231, event="return_to_cs")])
    dev, sim, ctx = _sim(src)
    port = dev.get_return_to_cs_output_port()
    samples = [port.Eval(ctx)[0]]
    for k in range(1, 40):
        sim.AdvanceTo(k * H)
        samples.append(port.Eval(ctx)[0])
    assert sum(samples) == 1.0
    assert set(samples) == {0.0, 1.0}
    # The event is read on the first tick with t >= at (t = 0.025) and is
    # visible during the following period.
    assert samples.index(1.0) == 6


def test_rerun_from_fresh_context_repeats_event():
    src = TimelineSource([OperatorEntry(at=0.01, event="return_to_cs")])
    dev = InputDevice(src)
    fired = []
    for _ in range(2):
        sim = Simulator(dev)
        sim.Initialize()
        n = 0
        for k in range(1, 10):
            sim.AdvanceTo(k * H)
            n += dev.get_return_to_cs_output_port().Eval(sim.get_context())[0]
        fired.append(n)
    assert fired == [1.0, 1.0]


def test_source_receives_previous_tick_time():
    src = _ScriptedSource(SourceReading())
    dev, sim, ctx = _sim(src)
    sim.AdvanceTo(2 * H + 1e-4)
    assert src.calls[0] == (0.0, -math.inf)
    assert src.calls[1][1] == 0.0 and src.calls[2][1] == pytest.approx(H)


def test_in_a_diagram():
    builder = DiagramBuilder()
    dev = builder.AddSystem(InputDevice(TimelineSource([])))
    builder.ExportOutput(dev.get_target_twists_output_port(), "twists")
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    assert diagram.GetOutputPort("twists").Eval(ctx).shape == (36,)


# ---------------------------------------------------------------- Meshcat source


def _packb(o):
    """Minimal msgpack encoder (enough to fake browser messages)."""
    if o is None:
        return b"\xc0"
    if o is True:
        return b"\xc3"
    if o is False:
        return b"\xc2"
    if isinstance(o, int):
        return bytes([o]) if 0 <= o < 128 else b"\xd3" + struct.pack(">q", o)
    if isinstance(o, float):
        return b"\xcb" + struct.pack(">d", o)
    if isinstance(o, str):
        b = o.encode()
        assert len(b) < 256
        return (bytes([0xA0 | len(b)]) if len(b) < 32 else b"\xd9" + bytes([len(b)])) + b
    if isinstance(o, (list, tuple)):
        head = bytes([0x90 | len(o)]) if len(o) < 16 else b"\xdc" + struct.pack(">H", len(o))
        return head + b"".join(_packb(x) for x in o)
    if isinstance(o, dict):
        assert len(o) < 16
        return bytes([0x80 | len(o)]) + b"".join(_packb(k) + _packb(v) for k, v in o.items())
    raise TypeError(o)


@pytest.fixture(scope="module")
def meshcat():
    return make_local_meshcat()


@pytest.fixture
def source(meshcat):
    src = MeshcatJoystickSource(meshcat)
    yield src
    src.close()
    assert meshcat.GetButtonNames() == []


def _press(meshcat, src, keycode, times=1):
    for _ in range(times):
        meshcat._InjectWebsocketMessage(message=_packb(
            {"type": "button", "name": src.button_name(keycode)}))


def _gamepad(meshcat, axes, buttons):
    meshcat._InjectWebsocketMessage(message=_packb(
        {"type": "gamepad", "name": "",
         "gamepad": {"index": 0, "button_values": [float(b) for b in buttons],
                     "axes": [float(a) for a in axes]}}))


def test_meshcat_source_starts_at_rest(meshcat, source):
    names = meshcat.GetButtonNames()
    assert len(names) == len(source.keymap) and "Return to CS [C]" in names
    assert len({kb.keycode for kb in source.keymap}) == len(source.keymap)
    r = source.read(0.0)
    assert isinstance(r, SourceReading)
    assert [j.lever for j in r.joysticks] == [(0.0, 0.0, 0.0)] * 2
    assert [j.target for j in r.joysticks] == ["right_foot", "right_hand"]
    assert [j.mode for j in r.joysticks] == ["translate", "translate"]
    assert not r.return_to_cs
    assert not source.gamepad_connected()


def test_meshcat_keyboard(meshcat, source):
    _press(meshcat, source, "Digit6")      # left joystick -> left_foot
    _press(meshcat, source, "KeyE", 3)     # z + 0.75
    _press(meshcat, source, "KeyW")        # x + 0.25
    r = source.read(0.0)
    assert r.joysticks[0] == Joystick("left_foot", "translate", (0.25, 0.0, 0.75))
    _press(meshcat, source, "KeyE", 3)     # saturates at 1
    assert source.read(0.0).joysticks[0].lever == (0.25, 0.0, 1.0)
    _press(meshcat, source, "KeyT")        # mode toggle zeroes the lever
    r = source.read(0.0)
    assert r.joysticks[0].mode == "rotate" and r.joysticks[0].lever == (0.0, 0.0, 0.0)
    _press(meshcat, source, "Equal")       # right joystick -> left_foot (6th target)
    _press(meshcat, source, "KeyJ", 2)     # right y + 0.5
    r = source.read(0.0)
    assert r.joysticks[1] == Joystick("left_foot", "translate", (0.0, 0.5, 0.0))
    _press(meshcat, source, "Space")
    r = source.read(0.0)
    assert [j.lever for j in r.joysticks] == [(0.0, 0.0, 0.0)] * 2
    _press(meshcat, source, "KeyC")
    assert source.read(0.0).return_to_cs
    assert not source.read(0.0).return_to_cs   # once per press


def test_meshcat_source_drives_input_device(meshcat, source):
    dev, sim, ctx = _sim(source)
    _press(meshcat, source, "KeyE", 2)     # left joystick (right_foot) z + 0.5
    sim.AdvanceTo(0.5)
    y = dev.get_target_twists_output_port().Eval(ctx)
    assert y[RF_VZ] == pytest.approx(0.025, abs=1e-12)
    _press(meshcat, source, "KeyC")
    sim.AdvanceTo(0.5 + H)
    assert dev.get_return_to_cs_output_port().Eval(ctx)[0] == 1.0
    sim.AdvanceTo(0.5 + 2 * H)
    assert dev.get_return_to_cs_output_port().Eval(ctx)[0] == 0.0


def test_meshcat_gamepad():
    # A fresh Meshcat: gamepad status cannot be "disconnected" again.
    meshcat = make_local_meshcat()
    src = MeshcatJoystickSource(meshcat)
    buttons = [0.0] * 17
    # left stick pushed forward (axis 1 = -1) and right; right trigger half, bumper held.
    b = list(buttons)
    b[7], b[5] = 0.5, 1.0
    _gamepad(meshcat, [0.55, -1.0, 0.0, 0.0], b)
    assert src.gamepad_connected()
    r = src.read(0.0)
    np.testing.assert_allclose(r.joysticks[0].lever, [1.0, -0.5, 0.0])
    np.testing.assert_allclose(r.joysticks[1].lever, [0.0, 0.0, -0.5])
    # D-pad right: next target for the left joystick (right_foot -> left_foot),
    # acts once per press.
    b = list(buttons)
    b[15] = 1.0
    _gamepad(meshcat, [0.05, 0.0, 0.0, 0.0], b)   # inside the dead zone
    r = src.read(0.0)
    assert r.joysticks[0].target == "left_foot"
    assert r.joysticks[0].lever == (0.0, 0.0, 0.0)
    assert src.read(0.0).joysticks[0].target == "left_foot"   # still held
    b = list(buttons)
    b[9] = 1.0                                      # Start = Return to CS
    _gamepad(meshcat, [0.0] * 4, b)
    assert src.read(0.0).return_to_cs
    assert not src.read(0.0).return_to_cs
    # Keyboard nudges are ignored while a gamepad is connected.
    _press(meshcat, src, "KeyE")
    assert src.read(0.0).joysticks[0].lever == (0.0, 0.0, 0.0)
    src.close()
    assert meshcat.GetButtonNames() == []
    with pytest.raises(RuntimeError):
        src.read(0.0)
