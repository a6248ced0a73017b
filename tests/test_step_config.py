"""The capture step's configuration (systems/stepping/step_config.py): one test per validation rule."""
import dataclasses

import numpy as np
import pytest

from diagrams.scenario import ScenarioError, load_scenario, validate_scenario
from systems.stepping.step_config import FRACTIONS_FROM_ZERO, SETTLE_FRACTIONS, UNIT_FRACTIONS, CaptureStepConfig

_NUMBERS = [f.name for f in dataclasses.fields(CaptureStepConfig) if f.type in (float, "float")]
_POSITIVE = [n for n in _NUMBERS if n not in FRACTIONS_FROM_ZERO]


def config(**kw):
    return dataclasses.replace(CaptureStepConfig(), **kw)


def test_the_defaults_are_valid_and_every_field_is_a_switch_or_a_number():
    CaptureStepConfig().validate()
    switches = [f.name for f in dataclasses.fields(CaptureStepConfig) if f.type in (bool, "bool")]
    assert sorted(_NUMBERS + switches) == sorted(f.name for f in dataclasses.fields(CaptureStepConfig))
    assert set(FRACTIONS_FROM_ZERO) | set(SETTLE_FRACTIONS) | set(UNIT_FRACTIONS) <= set(_NUMBERS)


# one row per validation rule: (the fields it covers, values it rejects, values it accepts, the allowed text)
_RULES = {
    "positive": (_POSITIVE, [0.0, -1.0, np.nan, np.inf], [], r"must be a positive number"),
    "fraction from zero": (list(FRACTIONS_FROM_ZERO), [-0.1, 1.0, np.nan], [0.0, 0.7], r"must be in \[0, 1\) \(0: off\)"),
    "settle fraction": (list(SETTLE_FRACTIONS), [0.6], [0.5], r"must be in \(0, 0\.5\]"),
    "unit fraction": (list(UNIT_FRACTIONS), [1.5], [1.0, 0.25], r"must be in \(0, 1\]"),
}


@pytest.mark.parametrize("rule", sorted(_RULES))
def test_validate_names_the_field_and_what_its_rule_allows(rule):
    names, bad, good, allowed = _RULES[rule]
    for name in names:
        for value in bad:
            with pytest.raises(ValueError, match=rf"^stabilizer\.step\.{name}: .* is not allowed; {allowed}"):
                config(**{name: value}).validate()
        for value in good:
            config(**{name: value}).validate()


def test_validate_rejects_a_steering_window_longer_than_the_hand_over_delay():
    with pytest.raises(ValueError, match=r"stabilizer\.step\.steer_window: 2\.0 .*stabilizer\.step\.reanchor_time"):
        config(steer_window=2.0, reanchor_time=2.0).validate()
    config(steer_window=1.9, reanchor_time=2.0).validate()


def test_validate_rejects_a_crouch_load_band_beyond_the_weight():
    with pytest.raises(ValueError, match=r"stabilizer\.step\.crouch_load_span: 0\.8 .*at most 1 \(the weight\)"):
        config(crouch_load=0.3, crouch_load_span=0.8).validate()
    config(crouch_load=0.3, crouch_load_span=0.7).validate()
    config(crouch_load=0.0, crouch_load_span=1.0).validate()


def test_a_scenario_sets_the_section_from_yaml_and_its_errors_name_the_path(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("base: standing\nstabilizer:\n  step:\n    swing_time: 0.25\n    crossover: false\n")
    s = load_scenario(str(path))
    assert s.stabilizer.step.swing_time == 0.25 and s.stabilizer.step.crossover is False
    assert s.stabilizer.step.crouch == CaptureStepConfig().crouch, "the other fields keep their defaults"
    s.stabilizer.step.landing_yield = 1.0
    with pytest.raises(ScenarioError, match=r"stabilizer\.step\.landing_yield: 1\.0 is not allowed"):
        validate_scenario(s)


def test_validate_rejects_a_crouch_bound_the_swing_cannot_keep():
    """6 cm in 0.2 s cannot be done accelerating at 0.4 g (it needs 0.405 g, accelerating
    over 80 % of the swing); 0 switches the bound off."""
    with pytest.raises(ValueError, match=r"stabilizer\.step\.crouch_accel: 0\.4 .*needs at least 0\.405"):
        config(crouch_accel=0.4).validate()
    config(crouch_accel=0.41).validate()
    config(crouch_accel=0.0).validate()
    with pytest.raises(ValueError, match=r"stabilizer\.step\.crouch_accel: 1\.0 .*\[0, 1\)"):
        config(crouch_accel=1.0).validate()
