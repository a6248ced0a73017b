"""Tests of systems/operator/joystick.py: timeline contract, validation, mapping."""

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

from systems.operator.joystick import (
    TARGETS,
    Joystick,
    OperatorEntry,
    TimelineError,
    TimelineSource,
    check_timeline,
    timeline_errors,
    sanitize_lever,
    twist_slice,
    twists_from_levers,
    validate_timeline,
)

PAPER_YAML = """
operator:
  - {start: 0.0, end: 8.5, target: right_foot, mode: translate, lever: [0.0, 0.0, -0.5]}
  - {start: 12.0, end: 19.0, target: right_foot, mode: translate, lever: [0.0, 0.0, 0.5]}
  - {at: 22.0, event: return_to_cs}
"""


@dataclass
class _Scenario:
    operator: list[OperatorEntry] = field(default_factory=list)


def _seg(**kw):
    d = dict(start=0.0, end=1.0, target="right_foot", mode="translate", lever=[0.0, 0.0, 0.5])
    d.update(kw)
    return OperatorEntry(**d)


# ---------------------------------------------------------------- YAML contract


def test_yaml_example_parses_with_yaml_load_typed():
    s = yaml_load_typed(schema=_Scenario, data=PAPER_YAML)
    assert s.operator == [
        OperatorEntry(start=0.0, end=8.5, target="right_foot", mode="translate",
                      lever=[0.0, 0.0, -0.5]),
        OperatorEntry(start=12.0, end=19.0, target="right_foot", mode="translate",
                      lever=[0.0, 0.0, 0.5]),
        OperatorEntry(at=22.0, event="return_to_cs"),
    ]
    assert s.operator[2].is_event and s.operator[0].is_segment
    assert timeline_errors(s.operator) == []
    assert validate_timeline(s.operator) == []
    assert check_timeline(s.operator) == s.operator


def test_yaml_unknown_field_is_rejected_by_loader():
    with pytest.raises(RuntimeError, match="targt"):
        yaml_load_typed(schema=_Scenario,
                        data="operator:\n  - {start: 0, end: 1, targt: head}\n")


def test_plain_dicts_are_accepted_and_unknown_keys_named():
    entries = [dict(start=0.0, end=1.0, target="head", mode="rotate", lever=[1, 0, 0])]
    assert timeline_errors(entries) == []
    errs = timeline_errors([{"start": 0.0, "end": 1.0, "targt": "head"}])
    assert errs and errs[0].startswith("operator[0].targt:")


# ---------------------------------------------------------------- validation


def _one_error(entries, prefix):
    errs = timeline_errors(entries)
    assert any(e.startswith(prefix) for e in errs), errs
    with pytest.raises(TimelineError) as info:
        validate_timeline(entries)
    assert isinstance(info.value, ValueError)
    assert prefix in str(info.value)
    assert info.value.errors == errs
    with pytest.raises(TimelineError):
        check_timeline(entries)
    return [e for e in errs if e.startswith(prefix)][0]


def test_bad_target_message_names_index_field_and_allowed_values():
    entries = [_seg(), _seg(start=2.0, end=3.0, target="rigth_foot")]
    msg = _one_error(entries, "operator[1].target:")
    assert msg == ("operator[1].target: 'rigth_foot' is not one of head, right_hand, "
                   "left_hand, torso, right_foot, left_foot")


@pytest.mark.parametrize("kw, prefix, words", [
    (dict(mode="spin"), "operator[0].mode:", "translate, rotate"),
    (dict(start=2.0, end=1.0), "operator[0].end:", "greater than start"),
    (dict(start=1.0, end=1.0), "operator[0].end:", "greater than start"),
    (dict(start=-1.0, end=1.0), "operator[0].start:", ">= 0"),
    (dict(start=None), "operator[0].start:", "missing"),
    (dict(end=None), "operator[0].end:", "missing"),
    (dict(end=math.nan), "operator[0].end:", "finite"),
    (dict(lever=[0.0, 1.0]), "operator[0].lever:", "3 numbers"),
    (dict(lever=[0.0, 1.5, 0.0]), "operator[0].lever[1]:", "[-1, 1]"),
    (dict(lever=[math.inf, 0.0, 0.0]), "operator[0].lever[0]:", "finite"),
    (dict(lever=[0.0, 0.0, math.nan]), "operator[0].lever[2]:", "finite"),
])
def test_bad_segment_fields(kw, prefix, words):
    msg = _one_error([_seg(**kw)], prefix)
    assert words in msg


@pytest.mark.parametrize("entry, prefix, words", [
    (OperatorEntry(at=-1.0, event="return_to_cs"), "operator[0].at:", ">= 0"),
    (OperatorEntry(at=1.0, event="reboot"), "operator[0].event:", "return_to_cs"),
    (OperatorEntry(event="return_to_cs"), "operator[0].at:", "missing"),
    (OperatorEntry(at=1.0), "operator[0].event:", "return_to_cs"),
    (OperatorEntry(at=1.0, event="return_to_cs", start=0.0, end=2.0),
     "operator[0].start:", "either a segment or an event"),
    (OperatorEntry(at=1.0, event="return_to_cs", target="head"),
     "operator[0].target:", "either a segment or an event"),
    (OperatorEntry(at=1.0, event="return_to_cs", lever=[0, 0, 1]),
     "operator[0].lever:", "either a segment or an event"),
])
def test_bad_event_fields(entry, prefix, words):
    msg = _one_error([entry], prefix)
    assert words in msg


def test_empty_entry_is_an_incomplete_segment():
    errs = timeline_errors([OperatorEntry()])
    for f in ("start", "end", "target", "mode"):
        assert any(e.startswith(f"operator[0].{f}:") for e in errs), errs


def test_two_overlapping_segments_on_different_targets_are_fine():
    entries = [_seg(start=0.0, end=2.0), _seg(start=1.0, end=3.0, target="right_hand")]
    assert timeline_errors(entries) == []


def test_touching_segments_on_same_target_are_fine():
    assert timeline_errors([_seg(start=0.0, end=1.0), _seg(start=1.0, end=2.0)]) == []


def test_overlap_on_same_target_is_an_error():
    entries = [_seg(start=0.0, end=2.0), _seg(start=1.0, end=3.0, mode="rotate")]
    msg = _one_error(entries, "operator[1].start:")
    assert "operator[0]" in msg and "same target" in msg


def test_three_overlapping_segments_is_an_error():
    entries = [_seg(start=0.0, end=5.0, target="head"),
               _seg(start=1.0, end=5.0, target="torso"),
               _seg(start=2.0, end=3.0, target="left_hand")]
    msg = _one_error(entries, "operator[2].start:")
    assert "3 segments" in msg and "at most 2" in msg


def test_three_segments_not_all_at_once_are_fine():
    entries = [_seg(start=0.0, end=2.0, target="head"),
               _seg(start=1.0, end=3.0, target="torso"),
               _seg(start=2.0, end=4.0, target="left_hand")]
    assert timeline_errors(entries) == []


def test_all_errors_are_reported():
    entries = [_seg(target="x"), _seg(start=3.0, end=4.0, mode="y")]
    errs = timeline_errors(entries)
    assert any(e.startswith("operator[0].target:") for e in errs)
    assert any(e.startswith("operator[1].mode:") for e in errs)
    with pytest.raises(TimelineError) as info:
        TimelineSource(entries)
    assert len(info.value.errors) == len(errs)


# ---------------------------------------------------------------- mapping


def test_right_foot_translate_maps_to_vz():
    m = twists_from_levers([Joystick("right_foot", "translate", [0.0, 0.0, -0.5]), Joystick()],
                           max_linear_speed=0.05, max_angular_speed=0.2)
    expected = np.zeros(36)
    expected[6 * 4 + 5] = -0.025
    np.testing.assert_allclose(m.twists, expected, atol=1e-15)
    assert m.bad_count == 0
    np.testing.assert_array_equal(m.levers, [0, 0, -0.5, 0, 0, 0])


def test_rotate_goes_to_angular_part():
    m = twists_from_levers([Joystick("head", "rotate", [0.5, -1.0, 0.25]), Joystick()],
                           max_linear_speed=0.05, max_angular_speed=0.2)
    expected = np.zeros(36)
    expected[0:3] = [0.1, -0.2, 0.05]
    np.testing.assert_allclose(m.twists, expected, atol=1e-15)


def test_two_joysticks_at_once():
    m = twists_from_levers([Joystick("right_foot", "translate", [1.0, 0.0, 0.0]),
                            Joystick("left_hand", "rotate", [0.0, 0.0, -1.0])],
                           max_linear_speed=0.05, max_angular_speed=0.2)
    expected = np.zeros(36)
    expected[6 * TARGETS.index("right_foot") + 3] = 0.05
    expected[6 * TARGETS.index("left_hand") + 2] = -0.2
    np.testing.assert_allclose(m.twists, expected, atol=1e-15)
    assert twist_slice("left_hand") == slice(12, 18)


def test_same_target_same_mode_adds_and_clips():
    m = twists_from_levers([Joystick("torso", "translate", [0.75, 0.5, 0.0]),
                            Joystick("torso", "translate", [0.75, -0.25, 0.0])],
                           max_linear_speed=0.1, max_angular_speed=0.2)
    np.testing.assert_allclose(m.twists[21:24], [0.1, 0.025, 0.0])


def test_no_target_selected_commands_nothing():
    m = twists_from_levers([Joystick("", "translate", [1, 1, 1]), Joystick()], 0.05, 0.2)
    assert not m.twists.any()
    np.testing.assert_array_equal(m.levers[:3], [1, 1, 1])


def test_unknown_target_or_mode_raises():
    with pytest.raises(ValueError, match="target"):
        twists_from_levers([Joystick("tail", "translate"), Joystick()], 0.05, 0.2)
    with pytest.raises(ValueError, match="mode"):
        twists_from_levers([Joystick("head", "spin"), Joystick()], 0.05, 0.2)


def test_sanitize_lever():
    clean, n = sanitize_lever([math.nan, math.inf, 1.7])
    np.testing.assert_array_equal(clean, [0.0, 0.0, 1.0])
    assert n == 3
    clean, n = sanitize_lever([-math.inf, -2.0, 0.3])
    np.testing.assert_array_equal(clean, [0.0, -1.0, 0.3])
    assert n == 2
    clean, n = sanitize_lever([0.1, 0.2])
    np.testing.assert_array_equal(clean, [0, 0, 0])
    assert n == 3
    clean, n = sanitize_lever(None)
    assert n == 3 and not clean.any()


def test_bad_lever_never_reaches_twists():
    m = twists_from_levers([Joystick("right_foot", "translate", [math.nan, math.inf, 1.7]),
                            Joystick("head", "rotate", [-5.0, 0.0, 0.0])], 0.05, 0.2)
    assert np.all(np.isfinite(m.twists))
    np.testing.assert_allclose(m.twists[27:30], [0.0, 0.0, 0.05])
    np.testing.assert_allclose(m.twists[0:3], [-0.2, 0.0, 0.0])
    assert m.bad_count == 4


# ---------------------------------------------------------------- timeline source


def test_timeline_source_plays_paper_example():
    src = TimelineSource(yaml_load_typed(schema=_Scenario, data=PAPER_YAML).operator)
    r = src.read(1.0)
    assert r.joysticks[0] == Joystick("right_foot", "translate", (0.0, 0.0, -0.5))
    assert r.joysticks[1].target == ""
    assert not r.return_to_cs
    assert src.read(10.0).joysticks[0].target == ""       # gap between segments
    assert src.read(8.5).joysticks[0].target == ""        # end is exclusive
    assert src.read(12.0).joysticks[0].lever == (0.0, 0.0, 0.5)


def test_two_segments_use_two_joysticks():
    src = TimelineSource([_seg(start=0.0, end=2.0, target="head"),
                          _seg(start=1.0, end=3.0, target="torso"),
                          _seg(start=2.5, end=4.0, target="left_hand")])
    assert [j for j, _ in src.segments] == [0, 1, 0]
    r = src.read(1.5)
    assert (r.joysticks[0].target, r.joysticks[1].target) == ("head", "torso")
    r = src.read(2.7)
    assert (r.joysticks[0].target, r.joysticks[1].target) == ("left_hand", "torso")


def test_event_fires_once_when_crossing():
    src = TimelineSource([OperatorEntry(at=0.012, event="return_to_cs")])
    ticks = [k * 0.005 for k in range(10)]
    fired = [src.read(t).return_to_cs for t in ticks]
    assert fired == [False, False, False, True] + [False] * 6
    # With explicit t_prev the source is stateless.
    assert src.read(0.015, 0.010).return_to_cs
    assert not src.read(0.020, 0.015).return_to_cs


def test_event_at_zero_fires_on_first_tick():
    src = TimelineSource([OperatorEntry(at=0.0, event="return_to_cs")])
    assert src.read(0.0).return_to_cs
    assert not src.read(0.005).return_to_cs
