"""The remote operator station over LCM, in-process (memq://, never multicast)."""
import numpy as np
import pytest
from pydrake.lcm import DrakeLcm

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.scenario import load_scenario
from systems.operator.input_device import InputDevice
from systems.operator.joystick import Joystick, SourceReading, twist_slice
from systems.operator.lcm_joystick import MESSAGE_SIZE, LcmJoystickSource, decode_reading, encode_reading


def reading(target="right_foot", mode="translate", lever=(0.0, 0.0, 0.5), other=("", "rotate", (0, 0, 0)),
            return_to_cs=False):
    return SourceReading(joysticks=(Joystick(target, mode, lever), Joystick(*other)), return_to_cs=return_to_cs)


def test_message_round_trip():
    r = reading(other=("left_hand", "rotate", (0.25, -1.0, 0.0)), return_to_cs=True)
    msg = encode_reading(r)
    assert len(msg) == MESSAGE_SIZE == 57
    back = decode_reading(msg)
    assert back.return_to_cs
    assert [(j.target, j.mode, tuple(j.lever)) for j in back.joysticks] == \
        [("right_foot", "translate", (0.0, 0.0, 0.5)), ("left_hand", "rotate", (0.25, -1.0, 0.0))]


@pytest.mark.parametrize("bad", [b"", b"XXXX" + bytes(53), encode_reading(reading())[:-1]])
def test_bad_messages_are_rejected(bad):
    with pytest.raises(ValueError, match="message"):
        decode_reading(bad)


def test_encode_names_a_bad_target():
    with pytest.raises(ValueError, match="target: 'knee'"):
        encode_reading(reading(target="knee"))


def test_source_latest_message_events_bad_count_and_staleness():
    lcm = DrakeLcm("memq://")
    source = LcmJoystickSource(lcm, stale_after=0.5)
    assert source.read(0.0).joysticks[0].target == ""        # nothing received yet
    lcm.Publish(source.channel, encode_reading(reading(return_to_cs=True)))
    lcm.Publish(source.channel, b"garbage")
    r = source.read(0.005)
    assert r.joysticks[0].target == "right_foot" and r.return_to_cs
    assert source.bad_messages == 1
    r = source.read(0.010)
    assert r.joysticks[0].target == "right_foot" and not r.return_to_cs   # the event fires once
    r = source.read(0.6)                                                   # link silent > 0.5 s
    assert r.joysticks[0].target == "" and tuple(r.joysticks[0].lever) == (0.0, 0.0, 0.0)


def test_remote_operator_lifts_the_right_foot_command_through_the_supervisor():
    """A right-foot lift from the station: CS -> LBS (Transition 1) and r_ref moves to the left."""
    lcm = DrakeLcm("memq://")
    source = LcmJoystickSource(lcm, stale_after=10.0)
    station = MakeHumanoidDiagram(load_scenario("standing"), operator_source=source)
    assert station.systems["input_device"].source is source
    lcm.Publish(source.channel, encode_reading(reading(lever=(0.0, 0.0, 1.0))))
    log = simulate(station, duration=0.5).log
    assert log["support_state"][-1] == "LBS"
    assert log["operator_twists"][-1, twist_slice("right_foot")][5] == pytest.approx(0.05, rel=1e-3)
    assert log["r_ref"][-1, 1] > log["r_ref"][0, 1] + 0.005   # toward the left sole (+y)
    assert np.max(log["p_r_sole"][:, 2]) < 0.002              # a loaded foot never lifts


def test_input_device_accepts_the_lcm_source():
    InputDevice(LcmJoystickSource(DrakeLcm("memq://")))


@pytest.mark.slow
def test_a_remote_torso_command_meets_the_same_governor_as_a_timeline():
    """The station's full torso roll and pitch stops at the governor's range: the governor
    sits in the diagram, behind every operator source."""
    lcm = DrakeLcm("memq://")
    source = LcmJoystickSource(lcm, stale_after=10.0)
    scenario = load_scenario("standing")
    station = MakeHumanoidDiagram(scenario, operator_source=source)
    lcm.Publish(source.channel, encode_reading(reading(target="torso", mode="rotate", lever=(-1.0, 1.0, 0.0))))
    log = simulate(station, duration=3.0).log
    roll, pitch = log["rpy_waist_ref"][-1, :2]
    slack = 0.01   # rad: the RMC's own base rotation (eq. 3 keeps the momentum) beside the wall's share
    assert scenario.governor.torso_roll[0] - slack <= roll < scenario.governor.torso_roll[0] + slack
    assert pitch <= scenario.governor.torso_pitch[1] + slack
    assert log["supervisor_reason"][-1].startswith("torso command slowed")
