"""Push recovery tools (diagrams/push_recovery.py): scenario, survival, bisection, recovery, plot."""
import dataclasses
import math

import numpy as np

from systems.humanoid_model import JOINT_NAMES
import pytest

from diagrams import push_recovery
from diagrams.humanoid_diagram import SimulationResult
from diagrams.push_recovery import (RECOVERY_TARGET, ankle_strategy_bound, lip_push_bound, max_survived_impulse,
                                    plot_zmp_error, push_scenario, push_table, recovery_profile, recovery_sweep,
                                    sloped, summarize_profile, survives, sweep_impulses, zmp_recovery_time)
from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.scenario import Disturbance, load_scenario, validate_scenario
from systems.stepping.capture_step import LANDED, SETTLE_SCALE, CaptureStepState
from systems.humanoid_model import SOLE_X, joint_position_limits
from systems.operator.joystick import OperatorEntry
from systems.balance.leg_ik import rot_z
from systems.balance.stabilizer_laws import StabilizerGains
from systems.stepping.step_config import CaptureStepConfig
from systems.zmp import convex_hull, distance_inside_polygon, sole_centre, sole_polygon_in_world


def test_push_scenario_builds_one_waist_push_and_clears_the_operator():
    base = load_scenario("experiment1")
    assert base.operator, "experiment1 ships an operator timeline"
    s = push_scenario(base, "lateral", 12.0, stabilizer=False, push_start=1.0, push_duration=0.2, settle=2.0)
    validate_scenario(s)
    assert s.operator == []
    assert len(s.disturbances) == 1
    d = s.disturbances[0]
    assert d.body == "waist"
    assert (d.start, d.end) == pytest.approx((1.0, 1.2))
    np.testing.assert_allclose(d.force, [0.0, 60.0, 0.0])   # 12 N s / 0.2 s along +y
    assert s.duration == pytest.approx(3.2)
    assert s.stabilizer.enabled is False
    assert base.operator and base.stabilizer.enabled, "the base is not modified"

    f = push_scenario("standing", "forward", 5.0, stabilizer=True)
    np.testing.assert_allclose(f.disturbances[0].force, [50.0, 0.0, 0.0])
    assert (f.disturbances[0].start, f.disturbances[0].end) == pytest.approx((1.5, 1.6))
    assert f.stabilizer.enabled is True
    with pytest.raises(ValueError):
        push_scenario("standing", "up", 5.0, stabilizer=True)


@pytest.mark.slow
def test_small_push_is_survived_and_the_zmp_recovers():
    ok, result = survives("standing", "forward", 5.0, stabilizer=True, push_start=0.5, settle=2.0)
    assert ok, result.fall_reason
    t = result.log["t"]
    assert t[-1] == pytest.approx(2.6, abs=0.01)
    push_end = 0.6
    # The push did move the ZMP out of the band, and it came back within 1.5 s.
    err = np.linalg.norm(result.log["zmp"] - result.log["com_ref"][:, :2], axis=1)
    assert np.nanmax(err[(t > 0.5) & (t < 1.0)]) > 0.010
    rec = zmp_recovery_time(result, push_end)
    assert 0.0 < rec <= 1.5


def test_huge_push_falls_with_and_without_the_stabilizer():
    for on in (False, True):
        ok, result = survives("standing", "forward", 150.0, stabilizer=on, push_start=0.3, settle=1.5)
        assert not ok and result.fell and result.fall_reason
        assert zmp_recovery_time(result, 0.4) == math.inf


def test_max_survived_impulse_bisects(monkeypatch):
    calls = []

    def fake_survives(base, direction, impulse, *, stabilizer, **push):
        calls.append((base, direction, impulse, stabilizer, push))
        return impulse <= 50.0, None

    monkeypatch.setattr(push_recovery, "survives", fake_survives)
    # [0, 80] -> 40 survived -> [40, 80] -> 60 fell -> [40, 60]: 40, resolution 80 / 2**2 = 20.
    assert max_survived_impulse("standing", "forward", stabilizer=True, hi=80.0, iterations=2,
                                settle=1.0) == 40.0
    assert [c[2] for c in calls] == [40.0, 60.0]
    assert all(c[:2] == ("standing", "forward") and c[3] is True and c[4] == {"settle": 1.0} for c in calls)

    calls.clear()
    monkeypatch.setattr(push_recovery, "survives", lambda *a, **k: (calls.append(a[2]) or False, None))
    assert max_survived_impulse("standing", "lateral", stabilizer=False, hi=80.0, iterations=3) == 0.0
    assert calls == [40.0, 20.0, 10.0]


def _result(t, err_x, fell=False):
    t = np.asarray(t, float)
    zmp = np.column_stack([np.asarray(err_x, float), np.zeros_like(t)])
    log = {"t": t, "zmp": zmp, "com_ref": np.zeros((len(t), 3))}
    return SimulationResult(log=log, fell=fell, fall_reason="fell" if fell else "", wall_time=1.0)


def test_zmp_recovery_time_logic():
    t = np.arange(0.0, 3.0, 0.005)
    err = np.where((t > 1.0) & (t < 1.8), 0.03, 0.002)
    assert zmp_recovery_time(_result(t, err), push_end=1.1) == pytest.approx(1.8 - 1.1, abs=0.006)
    assert zmp_recovery_time(_result(t, np.full_like(t, 0.002)), push_end=1.1) == 0.0
    assert zmp_recovery_time(_result(t, np.where(t > 2.9, 0.02, 0.0)), push_end=1.1) == math.inf
    nan = np.where((t > 1.0) & (t < 2.0), np.nan, 0.0)     # unloaded: outside the band
    assert zmp_recovery_time(_result(t, nan), push_end=1.1) == pytest.approx(0.9, abs=0.006)
    assert zmp_recovery_time(_result(t, err, fell=True), push_end=1.1) == math.inf


def test_recovery_profile_pushes_at_each_fraction_and_summarizes_the_survived(monkeypatch):
    """A fake robot: the ZMP comes back 0.2 s after the push per 10 N s, falls beyond
    70 N s and steps beyond 40 N s."""
    t = np.arange(0.0, 6.0, 0.005)
    calls = []

    def fake_survives(base, direction, impulse, *, stabilizer, **push):
        calls.append((impulse, stabilizer, push))
        back = 1.6 + 0.02 * impulse
        result = _result(t, np.where((t > 1.5) & (t < back), 0.05, 0.0), fell=impulse > 70.0)
        result.log["capture_step_state"] = np.zeros((len(t), CaptureStepState.SIZE))
        result.log["capture_step_state"][t > 1.7, CaptureStepState.column("phase")] = 1.0 if impulse > 40.0 else 0.0
        # both feet off the ground for 20 ms from 60 N s on
        result.log["fz_l"] = result.log["fz_r"] = np.where((t > 1.7) & (t < 1.72) & (impulse >= 60.0), 0.0, 290.0)
        return not result.fell, result

    monkeypatch.setattr(push_recovery, "survives", fake_survives)
    profile = recovery_profile("standing", "forward", 80.0, fractions=(0.25, 0.5, 0.75, 1.0), settle=2.0)
    assert [c[0] for c in calls] == [20.0, 40.0, 60.0, 80.0]
    assert all(c[1] is True and c[2] == {"settle": 2.0} for c in calls)
    assert [p["fell"] for p in profile] == [False, False, False, True]
    assert [p["stepped"] for p in profile] == [False, False, True, True]
    for p, expected in zip(profile[:3], (0.4, 0.8, 1.2)):
        assert p["recovery"] == pytest.approx(expected, abs=0.006)
    assert [p["flight"] for p in profile] == pytest.approx([0.0, 0.0, 0.02, 0.02], abs=0.006)
    summary = summarize_profile(profile, target=1.0)
    assert summary == {"survived": 3, "met": 2, "worst": pytest.approx(1.2, abs=0.006), "met_up_to": 40.0,
                       "grounded_up_to": 40.0, "flights": 2}
    assert summarize_profile(profile[:1], target=0.1)["met_up_to"] == 0.0


def test_sweep_impulses_is_every_step_from_30_percent_up_to_the_maximum():
    assert sweep_impulses(60.0, 5.0) == [20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0]
    grid = sweep_impulses(68.4375, 1.0)
    assert grid[0] == 21.0 and grid[-2:] == [68.0, 68.4375] and np.allclose(np.diff(grid[:-1]), 1.0)
    assert sweep_impulses(28.125, 0.5)[:2] == [8.5, 9.0]
    with pytest.raises(ValueError, match="step"):
        sweep_impulses(60.0, 0.0)


@pytest.mark.slow
def test_a_sweep_in_two_processes_gives_the_same_pushes_as_one():
    """Each push is its own simulation: run in worker processes, the sweep's falls, steps
    and recoveries are those of the serial run, in the order of the impulses; a forward
    CS push past the unstabilized limit (33.8 N s) is caught by a step, a small one not."""
    serial = recovery_sweep("standing", "forward", [50.0, 10.0], settle=1.5)
    parallel = recovery_sweep("standing", "forward", [50.0, 10.0], settle=1.5, workers=2)
    assert parallel == serial
    assert [p["impulse"] for p in serial] == [50.0, 10.0]
    assert [p["stepped"] for p in serial] == [True, False] and not any(p["fell"] for p in serial)
    assert serial[0]["recovery"] <= RECOVERY_TARGET and serial[1]["recovery"] < serial[0]["recovery"]


def test_plot_zmp_error_writes_a_png(tmp_path):
    path = tmp_path / "zmp_error.png"
    results = plot_zmp_error("standing", "forward", 5.0, path, push_start=0.2, settle=0.3)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(results) == {"off", "on"}
    assert all(r.log["t"][-1] == pytest.approx(0.6, abs=0.01) for r in results.values())


def _lip_end_state(mass, z, d, force, duration, dt=1e-5):
    """Integrates the LIP with its ZMP pinned at the edge (x = d) under ``force``: (x, xdot) at the end."""
    omega2 = 9.81 / z
    x, v = 0.0, 0.0
    for _ in range(int(round(duration / dt))):
        a = omega2 * (x - d) + force / mass
        x, v = x + v * dt + 0.5 * a * dt * dt, v + a * dt
    return x, v


def test_lip_push_bound_leaves_the_capture_point_on_the_edge():
    m, z, d, T = 58.0, 0.76, 0.12, 0.1
    omega = math.sqrt(9.81 / z)
    bound = lip_push_bound(m, z, d, T)
    x, v = _lip_end_state(m, z, d, bound / T, T)
    assert x + v / omega == pytest.approx(d, abs=2e-5)          # exactly capturable
    x, v = _lip_end_state(m, z, d, 1.05 * bound / T, T)
    assert x + v / omega > d + 1e-3                              # 5 % more is not
    # An instantaneous push may change the velocity by omega d at most.
    assert lip_push_bound(m, z, d, 0.0) == pytest.approx(m * omega * d)
    assert lip_push_bound(m, z, d, 1e-6) == pytest.approx(m * omega * d, rel=1e-5)
    assert lip_push_bound(m, z, d, 0.2) > bound > m * omega * d  # a longer push can be resisted longer
    assert lip_push_bound(m, z, 2 * d, T) == pytest.approx(2 * bound)
    with pytest.raises(ValueError):
        lip_push_bound(m, -z, d, T)


def test_ankle_strategy_bound_uses_the_soles_on_the_ground():
    m, z = 58.0, 0.764
    omega = math.sqrt(9.81 / z)
    factor = lip_push_bound(1.0, z, 1.0, 0.1) / omega   # the push-duration factor at this height
    # CS: the CoM starts above the middle of the sole centres; forward, the toe edge is
    # 0.135 m ahead of the ankles; lateral, the left sole's outer edge 0.095 + 0.06 m out.
    cs_forward = ankle_strategy_bound("standing", "forward")
    assert cs_forward == pytest.approx(m * omega * (0.135 - 0.0125) * factor, rel=0.03)
    cs_lateral = ankle_strategy_bound("standing", "lateral")
    assert cs_lateral == pytest.approx(m * omega * 0.155 * factor, rel=0.03)
    # LS (right foot up): only the left sole counts, its centre 0.085 m out.
    ls_lateral = ankle_strategy_bound("experiment1", "lateral")
    assert ls_lateral == pytest.approx(m * omega * (0.155 - 0.085) * factor, rel=0.03)
    with pytest.raises(ValueError):
        ankle_strategy_bound("standing", "up")


@pytest.mark.slow
def test_the_unstabilized_robot_reaches_the_ankle_strategy_bound():
    """Stiff position control makes the robot one rigid body: it rides a push out on its
    toes up to about the linear inverted pendulum's bound, and a push well beyond it
    tips it over. This is why the stabilizer (ZMP, inclination and foot reflexes) cannot
    add much to the largest survivable push: no step and no angular momentum."""
    bound = ankle_strategy_bound("standing", "forward")
    ok, result = survives("standing", "forward", 0.95 * bound, stabilizer=False, push_start=0.5, settle=2.5)
    assert ok, result.fall_reason
    ok, result = survives("standing", "forward", 1.3 * bound, stabilizer=False, push_start=0.5, settle=2.5)
    assert not ok and result.fell


def test_push_table_takes_its_cases_and_a_slope(monkeypatch):
    seen = []

    def fake_max(base, direction, *, stabilizer, **kw):
        seen.append((getattr(base, "ground_tilt_deg", base), direction, stabilizer, base.method))
        return 30.0 if stabilizer else 20.0

    result = SimulationResult(log={"t": np.array([0.0])}, fell=True, fall_reason="x", wall_time=0.0)
    monkeypatch.setattr(push_recovery, "max_survived_impulse", fake_max)
    monkeypatch.setattr(push_recovery, "survives", lambda *a, **k: (False, result))
    monkeypatch.setattr(push_recovery, "ankle_strategy_bound", lambda *a, **k: 25.0)
    slope = sloped("standing", 3.0)
    assert slope.ground_tilt_deg == [3.0, 0.0] and "3 deg lateral slope" in slope.description
    rows = push_table(iterations=1, progress=False, cases={"CS slope": slope})
    assert [(r["case"], r["direction"]) for r in rows] == [("CS slope", "forward"), ("CS slope", "lateral")]
    assert all(r["ratio"] == pytest.approx(1.5) and r["met"] for r in rows)
    assert all(tilt == [3.0, 0.0] for tilt, *_ in seen)
    # each row: without the stabilizer, the paper's method alone, every system
    assert [(on, method) for _, _, on, method in seen[:3]] == [(False, "full"), (True, "paper"), (True, "full")]
    assert all(r["paper"] == 30.0 for r in rows)


def test_ankle_strategy_bound_on_a_slope_counts_both_soles():
    flat = ankle_strategy_bound("standing", "lateral")
    assert ankle_strategy_bound(sloped("standing", 3.0), "lateral") == pytest.approx(flat, rel=0.02)


def stepped_side(log) -> int:
    """The side (0 left, 1 right) of the run's capture step; fails if there was none."""
    landed = log["capture_step_state"][:, CaptureStepState.column("phase")] == LANDED
    assert np.any(landed), "no capture step"
    return int(log["capture_step_state"][landed][-1][1])


@pytest.mark.slow
@pytest.mark.parametrize("case", ["standing", "experiment1"])
def test_a_capture_step_survives_a_forward_push_beyond_the_ankle_strategy(case):
    """1.7 times the ankle-strategy bound is more than 1.5 times the largest forward push
    the unstabilized robot survives (33.8 N s in CS, 33.1 N s in LS, by bisection). The
    stabilizer without its capture step falls there; with it, one foot steps ahead of the
    other and the robot stands on both, upright, its ZMP inside the new polygon."""
    impulse = 1.7 * ankle_strategy_bound(case, "forward")
    scenario = push_scenario(case, "forward", impulse, stabilizer=True, push_start=0.5, settle=2.5)
    scenario.stabilizer.step.enabled = False
    no_step = simulate(MakeHumanoidDiagram(scenario))
    assert no_step.fell
    ok, result = survives(case, "forward", impulse, stabilizer=True, push_start=0.5, settle=2.5)
    assert ok, result.fall_reason
    log = result.log
    side = stepped_side(log)
    swing = "lr"[int(side)]
    stance = "rl"[int(side)]
    p_swing, p_stance = log[f"p_{swing}_sole"][-1], log[f"p_{stance}_sole"][-1]
    assert p_swing[0] - p_stance[0] > 0.2, "the swing foot landed ahead"
    assert abs(p_swing[2]) < 0.005 and abs(p_stance[2]) < 0.005, "both soles on the ground"
    hull = convex_hull(np.vstack([sole_polygon_in_world(s, log[f"p_{s[0]}_sole"][-1], log[f"rpy_{s[0]}_sole"][-1][2])
                                  for s in ("left", "right")]))
    late = log["t"] > log["t"][-1] - 0.5
    for zmp in log["zmp"][late]:
        assert distance_inside_polygon(zmp, hull) > 0.01
    assert np.all(np.abs(log["rpy_waist"][late][:, :2]) < np.radians(5.0)), "upright"


@pytest.mark.slow
def test_after_a_capture_step_the_zmp_is_back_within_10_mm_in_1_5_s():
    """Issue 4's recovery target after a stepped push (50 N s forward in CS, 1.5 times
    the unstabilized limit): the ZMP is within 10 mm of its reference 1.5 s after the push
    for good (1.36 s measured; 1.71 s while the ZMP control integrated the post-touchdown
    transient). From touchdown until the planned CoM path is at rest, the ZMP control's
    waist offset is held."""
    ok, result = survives("standing", "forward", 50.0, stabilizer=True)
    assert ok, result.fall_reason
    log = result.log
    push_end = 1.6
    assert zmp_recovery_time(result, push_end) < RECOVERY_TARGET
    step_state = log["capture_step_state"]
    landed = step_state[:, 0] == LANDED
    assert np.any(landed), "no capture step"
    settle = step_state[landed][0, CaptureStepState.column("settle_time")]
    g = StabilizerGains()
    assert g.step.settle_time * SETTLE_SCALE[0] <= settle <= g.step.settle_time * SETTLE_SCALE[1]
    held = landed & (step_state[:, 2] < settle)
    dp = log["stabilizer_state"][held][:, 2:4]
    np.testing.assert_array_equal(dp, np.broadcast_to(dp[0], dp.shape))
    assert np.any(log["stabilizer_state"][landed & ~held][:, 2:4] != dp[0]), "released at rest"


def _stance_sole_height(p_xy, p_WS, z_soles, stance):
    """A stand-in for ``capture_step.ground_height``: the stance sole's height (the single-support aim)."""
    return p_WS[stance][2]


def _first_step(result):
    """(swing time s, swing side 0 left / 1 right, index of the touchdown) of the first step;
    the swing time is its clock's at touchdown (from the lift, after any wait of the lift gate)."""
    step, t = result.log["capture_step_state"], result.log["t"]
    swing, landed = np.flatnonzero(step[:, CaptureStepState.column("phase")] == 1), np.flatnonzero(step[:, CaptureStepState.column("phase")] == LANDED)
    assert len(swing) and len(landed), "a capture step was taken"
    clock = step[landed[0] - 1, CaptureStepState.column("t")] + (t[landed[0]] - t[landed[0] - 1])
    return clock, int(step[landed[0], CaptureStepState.column("side")]), int(landed[0])


def _with_gains(base, **gains):
    """``base`` (a scenario, changed in place, or a shipped scenario's name) with these
    stabilizer gains: fields of ``stabilizer.step`` (CaptureStepConfig) by name, a law's
    section as a dict (``dcm=dict(push=False)``)."""
    scenario = load_scenario(base) if isinstance(base, str) else base
    step_fields = {f.name for f in dataclasses.fields(CaptureStepConfig)}
    for name, value in gains.items():
        if name in step_fields:
            setattr(scenario.stabilizer.step, name, value)
        else:
            for field_name, v in value.items():
                setattr(getattr(scenario.stabilizer, name), field_name, v)
    return scenario


@pytest.mark.slow
def test_on_the_slope_a_lateral_step_is_not_held_off_its_zmp_by_the_waist_offset_clamp(monkeypatch):
    """40 N s along +y on the 3 deg lateral slope, pushed at t = 4 s (stepped out early, at
    a side edge). Aimed at the ground where it lands (``capture_step.ground_height``), the
    step's new stance needs less than the ZMP control's 4 cm of waist offset (37 mm), and
    without law 4's DCM feedback the ZMP is back within 1.5 s with the clamp at 4 cm.
    Aimed at the stance sole's height instead, the uphill foot lands short and the new
    stance needs more: the offset saturates at the 4 cm clamp (49 mm at 5 cm); the ZMP is
    back within 1.5 s at either clamp, and with the DCM feedback too. Run with narrower,
    lower steps to the side than the defaults (4 cm early margin, 2 cm apex, 45 cm reach):
    with the defaults the step aimed at the stance sole's height lands farther and the
    clamp does not bind."""
    from systems.stepping import capture_step

    def run(clamp, dcm_feedback):
        base = _with_gains(sloped("standing", 3.0), early_margin_side=0.04, swing_height_side=0.02,
                           max_width=0.45)
        scenario = push_scenario(base, "lateral", 40.0, stabilizer=True, push_start=4.0)
        scenario.stabilizer.zmp.max_offset = clamp
        scenario.stabilizer.dcm.enabled = dcm_feedback
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        assert np.any(result.log["capture_step_state"][:, CaptureStepState.column("phase")] == LANDED), "a capture step"
        return result
    aimed = run(0.04, False)
    assert zmp_recovery_time(aimed, 4.1) < RECOVERY_TARGET
    assert np.max(np.abs(aimed.log["stabilizer_state"][:, 3])) < 0.04 - 1e-3
    monkeypatch.setattr(capture_step, "ground_height", _stance_sole_height)
    assert zmp_recovery_time(run(StabilizerGains().zmp.max_offset, False), 4.1) < RECOVERY_TARGET
    clamped = run(0.04, False)
    assert zmp_recovery_time(clamped, 4.1) < RECOVERY_TARGET
    assert np.max(np.abs(clamped.log["stabilizer_state"][:, 3])) == pytest.approx(0.04)
    assert zmp_recovery_time(run(0.04, True), 4.1) < RECOVERY_TARGET


@pytest.mark.slow
def test_on_the_slope_a_long_step_is_not_lowered_onto_its_rear_ankles_limit(monkeypatch):
    """74 N s forward on the 3 deg lateral slope, pushed at t = 4 s: a 40 cm step, after
    which the waist comes down for reach (``crouch_for_reach``: 12 cm, its most). Lowered
    that far, the rear ankle stands at its -1.2 rad dorsiflexion limit from 1 s after
    the push on, its command clamped there, and what the laws ask of that sole is lost:
    the robot sinks and falls 2.5 s after the push (with the CoM settled in the middle,
    ``step.settle_fraction`` 0.5, it stood, the ZMP 10-14 mm behind its reference and
    back only after 1.68 s). The crouch kept so that each ankle stays
    ``step.ankle_margin`` (0.1 rad) inside its range: 7.5 cm, back in 1.15 s, and the
    rear ankle never reaches its limit."""
    from systems.stepping import capture_step
    from systems.humanoid_model import JOINT_NAMES

    def run():
        scenario = push_scenario(sloped("standing", 3.0), "forward", 74.0, stabilizer=True, push_start=4.0)
        station = MakeHumanoidDiagram(scenario)
        result = simulate(station)
        step = result.log["capture_step_state"]
        landed = step[:, CaptureStepState.column("phase")] == LANDED
        assert np.any(landed) and np.max(step[:, CaptureStepState.column("crouch")]) > 0.0, "a capture step, the waist lowered"
        rear = "lr"[1 - int(step[np.argmax(landed), CaptureStepState.column("side")])]
        lower, _ = joint_position_limits(station.plant)
        k = JOINT_NAMES.index(f"{rear}_ankle_pitch")
        at_limit = np.sum(landed & (result.log["q_cmd"][:, k] < lower[k] + 1e-6)) * 0.005
        return result, at_limit, float(np.max(step[:, CaptureStepState.column("crouch")]))

    kept, at_limit, crouch = run()
    assert not kept.fell, kept.fall_reason
    assert at_limit == 0.0 and crouch < 0.1
    assert zmp_recovery_time(kept, 4.1) < RECOVERY_TARGET
    monkeypatch.setattr(capture_step, "crouch_within_ankle_range", lambda crouch, *args, **kwargs: crouch)
    lowered, at_limit, crouch = run()
    assert at_limit > 0.5 and crouch == pytest.approx(0.12)
    assert zmp_recovery_time(lowered, 4.1) > zmp_recovery_time(kept, 4.1) + 0.2   # inf if it fell


@pytest.mark.slow
def test_on_the_slope_a_step_uphill_lands_where_it_was_aimed(monkeypatch):
    """66 N s along +y on the 3 deg lateral slope, pushed at t = 4 s: the left foot steps
    uphill, where the ground is 2 cm above the stance sole. Aimed at the ground there
    (``capture_step.ground_height``: the plane through both soles' measured heights) it
    touches down at y = 0.37 m and the ZMP is back within 1.5 s (1.22 s). Aimed at the
    stance sole's height instead, it strikes the slope at half its swing (0.1 s), 7 cm
    short, and the robot rocks over it: back after 1.68 s (with a 2 cm apex and a 45 cm
    reach: at y = 0.29 m, 2.05 s)."""
    from systems.stepping import capture_step

    def run():
        scenario = push_scenario(sloped("standing", 3.0), "lateral", 66.0, stabilizer=True, push_start=4.0)
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        swing_time, side, i = _first_step(result)
        assert side == 0, "the left foot steps"
        return result, swing_time, float(result.log["p_l_sole"][i, 1])

    aimed, aimed_swing, y = run()
    assert y > 0.35
    assert zmp_recovery_time(aimed, 4.1) < RECOVERY_TARGET
    monkeypatch.setattr(capture_step, "ground_height", _stance_sole_height)
    short, swing_time, y = run()
    assert swing_time < min(0.6 * StabilizerGains().step.swing_time, aimed_swing) and y < 0.32
    assert zmp_recovery_time(short, 4.1) > zmp_recovery_time(aimed, 4.1) + 0.2


def first_swing_and_recovery(base, direction, impulse, **gains):
    """(time of the first swing tick or None, ZMP recovery time, fell) of one stabilized push."""
    scenario = _with_gains(push_scenario(base, direction, impulse, stabilizer=True), **gains)
    result = simulate(MakeHumanoidDiagram(scenario))
    swinging = result.log["capture_step_state"][:, CaptureStepState.column("phase")] == 1
    first = float(result.log["t"][np.argmax(swinging)]) if np.any(swinging) else None
    return first, zmp_recovery_time(result, 1.6), result.fell


@pytest.mark.slow
def test_a_push_ridden_out_in_double_support_is_damped_by_the_ankles():
    """29 N s along +y in CS, ridden out without a step (just inside the side edge's early
    trigger, which 30 N s reaches): law 4's DCM feedback, on from when
    the capture point is 4 cm from the reference ZMP until the stance changes, drives it
    back through the ankles, and the ZMP is back within 10 mm 1.06 s after the push;
    without it (law 2's waist offset alone) 1.46 s."""
    def run(push_feedback):
        scenario = push_scenario("standing", "lateral", 29.0, stabilizer=True)
        scenario.stabilizer.dcm.push = push_feedback
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        assert not np.any(result.log["capture_step_state"][:, CaptureStepState.column("phase")] > 0), "no step"
        assert np.any(result.log["dcm_feedback"] == 2) == push_feedback
        return zmp_recovery_time(result, 1.6)
    damped, undamped = run(True), run(False)
    assert damped < RECOVERY_TARGET and damped < undamped - 0.2, (damped, undamped)


@pytest.mark.slow
def test_just_past_the_ankle_limit_the_robot_steps_at_once():
    """33.75 N s forward in CS (the unstabilized robot survives 33.8): the capture point
    stays a few mm inside the toes. With the early trigger (2 cm inside the edge) the robot
    steps while the push acts and its ZMP is back within 1.5 s; with the 2 cm outside
    trigger alone it rides the push out on its toes, back only after 2 s or more."""
    first, recovery, fell = first_swing_and_recovery("standing", "forward", 33.75)
    assert not fell and first is not None and first <= 1.6 and recovery < RECOVERY_TARGET, (first, recovery)
    first, recovery, fell = first_swing_and_recovery("standing", "forward", 33.75, early_margin=1e-9)
    assert not fell and first is None and recovery > 2.0, (first, recovery)


@pytest.mark.slow
def test_a_lateral_push_toward_the_loaded_foot_is_caught_by_an_early_step():
    """42 N s along +y in CS (the unstabilized robot survives 41.2): the left foot, about
    to carry all the weight, steps out while the push acts, and the robot stands on both
    feet with its ZMP back within 1.5 s (1.25 s). Stepping only once the capture point has
    left the polygon, the step comes 0.25 s later and the ZMP is back 0.3 s later."""
    ok, result = survives("standing", "lateral", 42.0, stabilizer=True)
    assert ok, result.fall_reason
    log = result.log
    assert stepped_side(log) == 0
    assert log["p_l_sole"][-1][1] - log["p_l_sole"][0][1] > 0.2, "the left foot stepped out"
    assert abs(log["p_l_sole"][-1][2]) < 0.005
    early = zmp_recovery_time(result, 1.6)
    assert early < RECOVERY_TARGET
    first_early, _, _ = first_swing_and_recovery("standing", "lateral", 42.0)
    first, late, fell = first_swing_and_recovery("standing", "lateral", 42.0, early_margin=1e-9,
                                                 early_margin_side=1e-9)
    assert first is not None and first > first_early + 0.2
    assert fell or late > early + 0.2


def _flight(log, after: float = 0.5) -> np.ndarray:
    """The samples after ``after`` s at which neither sole carries 5 N."""
    return (log["fz_l"] < 5.0) & (log["fz_r"] < 5.0) & (log["t"] > after)


@pytest.mark.slow
def test_the_loaded_foot_steps_out_only_once_the_other_is_pressed_down_and_loaded():
    """40 N s along +y in CS tips the body onto the left foot's outer edge and lifts the
    right foot; the capture step swings the left foot, which carries the weight. It lifts
    only once the right sole, pressed back onto the ground, carries ``step.lift_load``, so
    no sample has both soles unloaded. Without the gate the left foot lifts with the right
    in the air and the robot flies."""
    scenario = push_scenario("standing", "lateral", 40.0, stabilizer=True)
    assert scenario.stabilizer.step.lift_gate, "on by default"
    result = simulate(MakeHumanoidDiagram(scenario))
    assert not result.fell, result.fall_reason
    log = result.log
    assert stepped_side(log) == 0
    swing = np.flatnonzero(log["capture_step_state"][:, CaptureStepState.column("phase")] == 1)
    z0 = log["p_l_sole"][swing[0], 2]
    lifted = swing[log["p_l_sole"][swing, 2] > z0 + 0.002][0]
    assert log["fz_r"][swing[0]] < StabilizerGains().step.lift_load, "the right foot was in the air at the trigger"
    assert log["fz_r"][lifted] >= StabilizerGains().step.lift_load
    assert not np.any(_flight(log))
    scenario.stabilizer.step.lift_gate = False
    ungated = simulate(MakeHumanoidDiagram(scenario))
    assert stepped_side(ungated.log) == 0 and np.any(_flight(ungated.log))


@pytest.mark.slow
def test_a_push_past_the_polygon_steps_out_at_once_under_the_lift_gate():
    """76 N s along +y in CS: the right foot is in the air and the capture point leaves the
    polygon of both soles within a few ticks of the trigger; a wait for the right foot
    would be a fall, so the gate lets the left foot lift then (it waits only while xi is
    inside), and the robot stands."""
    result = simulate(MakeHumanoidDiagram(push_scenario("standing", "lateral", 76.0, stabilizer=True)))
    assert not result.fell, result.fall_reason
    step = result.log["capture_step_state"]
    swing = np.flatnonzero(step[:, CaptureStepState.column("phase")] == 1)
    waited = swing[step[swing, CaptureStepState.column("t")] == 0.0]
    assert 1 <= len(waited) <= 5, len(waited)
    assert result.log["fz_r"][waited[-1]] < StabilizerGains().step.lift_load, "it lifts with the right foot unloaded"


@pytest.mark.slow
def test_from_single_support_the_crouch_keeps_the_stance_sole_loaded():
    """46 N s forward in LS (half the stabilized limit): the right foot steps out while the
    left, on its toe, carries the robot. Lowering the waist on its plan (0.9 g at its peak),
    the body falls faster than the toe can hold it and the left sole leaves the ground
    for 30 ms with the right still in the air; the crouch held back while that sole carries
    less than ``step.crouch_load`` + ``step.crouch_load_span`` of the weight keeps it
    loaded."""
    def run(crouch_load):
        scenario = push_scenario("experiment1", "forward", 46.0, stabilizer=True)
        scenario.stabilizer.step.crouch_load = crouch_load
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        assert stepped_side(result.log) == 1
        return result.log

    assert not np.any(_flight(run(StabilizerGains().step.crouch_load)))
    assert np.sum(_flight(run(0.0))) >= 3


@pytest.mark.slow
def test_from_double_support_the_crouch_never_lowers_the_waist_faster_than_the_stance_sole_holds_it():
    """47 N s forward on the 3 deg lateral slope, pushed at t = 4 s: the right foot steps
    out from double support while the left, on its toe, carries the robot. On the quintic
    the waist is commanded down at up to 0.88 g; with the stance leg's tracking lag on top
    the CoM falls at 0.97 g and the left sole leaves the ground with the right in the air.
    The crouch bounded at ``step.crouch_accel`` (0.6 g) keeps a foot loaded throughout."""
    def run(crouch_accel):
        scenario = push_scenario(sloped("standing", 3.0), "forward", 47.0, stabilizer=True, push_start=4.0)
        scenario.stabilizer.step.crouch_accel = crouch_accel
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        step = result.log["capture_step_state"]
        assert stepped_side(result.log) == 1 and np.any(step[:, CaptureStepState.column("double")] == 1)
        return result.log

    assert not np.any(_flight(run(StabilizerGains().step.crouch_accel))), "bounded"
    assert np.any(_flight(run(0.0))), "the quintic"


@pytest.mark.slow
def test_a_forward_step_after_a_large_push_keeps_a_foot_on_the_ground_and_its_swing_low():
    """72 N s forward in CS (80 % of the stabilized maximum): the capture step's landing
    lies beyond the swing leg's reach for most of the swing. The swing sole is held at
    its path's top (``capture_step.within_reach``) instead of rising toward the hip, so it
    never comes down fast enough to take the weight off the stance foot: no sample has
    both soles unloaded, and the swing sole stays below its top plus 1 cm."""
    result = simulate(MakeHumanoidDiagram(push_scenario("standing", "forward", 72.0, stabilizer=True)))
    assert not result.fell, result.fall_reason
    log = result.log
    side = stepped_side(log)
    phase = log["capture_step_state"][:, CaptureStepState.column("phase")]
    swing = phase == 1
    p_start = log["capture_step_state"][np.flatnonzero(swing)[0], CaptureStepState.columns()["p_start"]]
    top = p_start[2] + StabilizerGains().step.swing_height
    z = log["p_l_sole" if side == 0 else "p_r_sole"][swing, 2]
    assert z.max() < top + 0.01, f"the swing sole rose to {z.max():.3f} m (top {top:.3f} m)"
    assert not np.any(_flight(log))


@pytest.mark.slow
def test_a_lateral_step_from_double_support_keeps_the_stance_sole_loaded_to_its_landing(monkeypatch):
    """32 N s along +y in CS (0.8 x the ankles' bound): the left foot steps out while the
    right, rolled onto its inner edge, carries the robot, and the capture point, measured
    from the whole body, moves back as the swing leg brakes. Its landing is re-aimed only
    while the sole's blend toward it accelerates (``capture_step.retarget_end``), so no
    sample has both soles unloaded; re-aimed through 0.6 of the swing, the path turns back
    in mid-flight, and the swing leg, fed that kink, unloads the right sole too."""
    def run():
        result = simulate(MakeHumanoidDiagram(push_scenario("standing", "lateral", 32.0, stabilizer=True)))
        assert not result.fell, result.fall_reason
        assert stepped_side(result.log) == 0
        return result.log

    log = run()
    assert np.any(log["capture_step_state"][:, CaptureStepState.column("phase")] == LANDED)
    assert not np.any(_flight(log)), log["t"][_flight(log)]
    from systems.stepping import capture_step
    monkeypatch.setattr(capture_step, "retarget_end", lambda state: 0.6)
    assert np.any(_flight(run()))


@pytest.mark.slow
def test_a_foot_put_down_after_a_push_toward_it_keeps_the_stance_sole_loaded(monkeypatch):
    """30 N s toward the free foot in LS: the capture step puts the right foot down about
    where it is, a step of 1-2 cm whose direction turns as its landing is re-aimed. Its
    apex does not follow that direction (``capture_step.SHORT_STEP``), so no sample has
    both soles unloaded; weighted by the short step's own direction, the apex drops by
    7 mm in one tick and the swing leg's kick, with the crouch on the quintic
    (``step.crouch_accel`` 0: 0.88 g down), unloads the left sole. Either keeps it loaded."""
    def run(crouch_accel=StabilizerGains().step.crouch_accel):
        scenario = push_scenario("experiment1", "lateral_right", 30.0, stabilizer=True)
        scenario.stabilizer.step.crouch_accel = crouch_accel
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        assert stepped_side(result.log) == 1
        return result.log

    assert not np.any(_flight(run()))
    assert not np.any(_flight(run(0.0)))
    from systems.stepping import capture_step
    monkeypatch.setattr(capture_step, "SHORT_STEP", 1e-6)
    assert not np.any(_flight(run()))
    assert np.any(_flight(run(0.0)))


@pytest.mark.slow
def test_the_crossed_leg_yields_at_once_so_that_its_touchdown_does_not_throw_the_body_up(monkeypatch):
    """28 N s toward the support foot in LS (the edge of what the crossover and its
    follow-up step catch): the crossed sole ends its swing up to 6 cm above the ground and
    reaches down with its knee lagging the command; at contact the crossed leg's yield
    acts past the joint rate limit (``capture_step.yields_at_once``), the lag is released
    at once, and no sample has both soles unloaded. Rate limited, the lag springs the body
    up while the follow-up foot lifts, and neither sole carries it."""
    def run():
        result = simulate(MakeHumanoidDiagram(push_scenario("experiment1", "lateral", 28.0, stabilizer=True)))
        assert not result.fell, result.fall_reason
        step = result.log["capture_step_state"]
        assert np.any(step[:, CaptureStepState.column("crossover")] == 1), "a crossover"
        assert np.any(step[:, CaptureStepState.column("follow")] == 2), "and its follow-up step"
        return result.log

    log = run()
    assert not np.any(_flight(log)), log["t"][_flight(log)]
    from systems.stepping import capture_step
    monkeypatch.setattr(capture_step, "yields_at_once", lambda state: False)
    assert np.any(_flight(run()))


@pytest.mark.slow
def test_a_forward_step_from_single_support_lands_without_a_rebound():
    """74 N s forward in LS (80 % of the stabilized maximum): the free foot, 3 cm up, swings
    45 cm ahead and lands on a nearly straight leg. The soles' contact is damped like rubber
    on a floor (``CONTACT_DISSIPATION``, ``GROUND_DISSIPATION``: restitution 0.1 at a 1 m/s
    touchdown), so the landing does not rebound: no sample has both soles unloaded. (On a
    contact of 2 s/m, restitution 0.4 at 1 m/s, this push left the ground for 20 ms
    after touchdown.)"""
    result = simulate(MakeHumanoidDiagram(push_scenario("experiment1", "forward", 74.0, stabilizer=True)))
    assert not result.fell, result.fall_reason
    log = result.log
    assert np.any(log["capture_step_state"][:, CaptureStepState.column("phase")] == LANDED)
    assert not np.any(_flight(log)), log["t"][_flight(log)]


@pytest.mark.slow
def test_the_landing_leg_yields_so_that_the_touchdown_does_not_throw_the_body_off_both_feet():
    """65 N s forward in LS (70 % of the stabilized maximum): the capture step lands the
    free foot far ahead, with an impact that bends the landing leg past its command. With
    ``landing_yield`` its command follows the bent leg for a while, and no sample after
    touchdown has both soles unloaded; with the yield off the PD springs the leg back and
    the body leaves the ground (10 ms)."""
    def touchdown_flight(landing_yield):
        scenario = _with_gains(push_scenario("experiment1", "forward", 65.0, stabilizer=True),
                               landing_yield=landing_yield)
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        log = result.log
        landed = np.flatnonzero(log["capture_step_state"][:, CaptureStepState.column("phase")] == LANDED)
        assert landed.size, "no capture step landed"
        return np.any(_flight(log) & (log["t"] >= log["t"][landed[0]]))

    assert not touchdown_flight(StabilizerGains().step.landing_yield)
    assert touchdown_flight(0.0)


@pytest.mark.slow
def test_a_mid_sized_lateral_push_is_stepped_out_before_it_lifts_the_far_foot():
    """35 N s along +y in CS (half the stabilized limit; the unstabilized robot survives
    it): the push's moment tips the body onto the left foot's outer edge. With the early
    trigger's margin at a side edge (``step.early_margin_side``) the left foot steps out
    while the push acts and the ZMP is back within 10 mm 1.01 s after it; with the 3 cm of
    a front or back edge the body rides the push out on the left edge with the right foot
    lifted, rocks back onto the right foot's edge, and is back only after 1.57 s (without
    law 4's DCM feedback after a push ridden out, ``dcm.push``; with it 1.39 s)."""
    first, recovery, fell = first_swing_and_recovery("standing", "lateral", 35.0)
    assert not fell and first is not None and first <= 1.6, (first, fell)
    assert recovery < 1.2, recovery
    first, recovery, fell = first_swing_and_recovery("standing", "lateral", 35.0, early_margin_side=0.03,
                                                     dcm=dict(push=False))
    assert not fell and first is None
    assert recovery > RECOVERY_TARGET, recovery


@pytest.mark.slow
def test_a_capture_step_keeps_every_joint_within_its_velocity_limit():
    """50 N s forward in LS, a 40 cm step: law 6 commands no joint faster than its declared
    6 rad/s, and no joint really moves more than 10 % faster (6.3 rad/s measured: the swing
    leg's PD, fed its command's velocity, overshoots it a little; 5.5 rad/s with a 0.3 s
    swing and no feed-forward). Without it, the reach limit and the crouch the swing knee is
    commanded at 33 rad/s near full stretch and both legs jump at touchdown, and the
    joints move at up to 15 rad/s."""
    limit = 6.0
    ok, result = survives("experiment1", "forward", 50.0, stabilizer=True)
    assert ok, result.fall_reason
    stepped_side(result.log)
    rates = np.abs(np.diff(result.log["q_cmd"], axis=0)) / 0.005
    assert rates.max() <= limit * (1.0 + 1e-9)
    assert np.abs(result.log["v_joints"]).max() < 1.1 * limit
    scenario = push_scenario("experiment1", "forward", 50.0, stabilizer=True)
    scenario.stabilizer.joints.speed_fraction = 100.0
    scenario.stabilizer.step.reach = 10.0
    scenario.stabilizer.step.crouch = 1e-9
    unlimited = simulate(MakeHumanoidDiagram(scenario))
    assert (np.abs(np.diff(unlimited.log["q_cmd"], axis=0)) / 0.005).max() > 5.0 * limit
    assert np.abs(unlimited.log["v_joints"]).max() > 1.5 * limit


@pytest.mark.slow
def test_single_support_ridden_out_on_the_toes_the_zmp_is_back_within_1_5_s():
    """27.2 N s forward in LS (0.9 x the ankle bound, no step): the robot rides it out on
    the support foot's toes. With the single-support ZMP filter at 2.5 rad/s its ZMP is
    back in 1.25 s; at 2 rad/s in 1.69 s."""
    ok, result = survives("experiment1", "forward", 27.2, stabilizer=True)
    assert ok, result.fall_reason
    assert np.all(result.log["capture_step_state"][:, CaptureStepState.column("phase")] == 0), "no step"
    assert zmp_recovery_time(result, 1.6) < RECOVERY_TARGET


@pytest.mark.slow
def test_a_capture_step_catches_a_single_support_push_toward_the_free_foot():
    """In LS a lateral push toward the free (right) foot: the unstabilized robot falls at
    30 N s (by the sweep in issue 4's note; its limit is below 1.5 x 20 N s), the
    stabilized one puts the right foot down beside the left and stands."""
    ok, _ = survives("experiment1", "lateral_right", 30.0, stabilizer=False)
    assert not ok
    ok, result = survives("experiment1", "lateral_right", 30.0, stabilizer=True)
    assert ok, result.fall_reason
    log = result.log
    assert stepped_side(log) == 1
    p_l, p_r = log["p_l_sole"][-1], log["p_r_sole"][-1]
    assert p_l[1] - p_r[1] > 0.16, "the right foot landed beside the left one, not on it"
    assert abs(p_r[2]) < 0.005


@pytest.mark.slow
def test_after_a_capture_step_the_stance_is_handed_to_the_generator_and_the_supervisor():
    """Three seconds after touchdown the reflex is idle again: the RMC generator's
    reference model stands where the robot stands, the supervisor has both feet down
    (xBS) with r_ref at the CoM, and the ZMP sits at the reference ZMP."""
    ok, result = survives("experiment1", "forward", 50.0, stabilizer=True, settle=5.5)
    assert ok, result.fall_reason
    log = result.log
    phases = log["capture_step_state"][:, CaptureStepState.column("phase")]
    assert LANDED in phases and phases[-1] == 0, "stepped, then idle"
    # meanwhile the supervisor held the operator's foot commands, and said why
    assert all(r.startswith("capture step") for r in log["supervisor_reason"][phases == LANDED][1:])
    assert log["support_state"][-1] in ("LBS", "RBS")
    soles_ref = log["sole_poses_ref"][-1]
    for i, key in ((0, "p_l_sole"), (4, "p_r_sole")):
        np.testing.assert_allclose(soles_ref[i:i + 2], log[key][-1][:2], atol=0.01)
    np.testing.assert_allclose(log["com_ref"][-1][:2], log["com"][-1][:2], atol=0.01)
    np.testing.assert_allclose(log["r_ref"][-1][:2], log["com_ref"][-1][:2], atol=0.005)
    late = log["t"] > log["t"][-1] - 0.5
    err = np.linalg.norm(log["zmp"][late] - log["com_ref"][late][:, :2], axis=1)
    assert np.max(err) < 0.010


@pytest.mark.slow
def test_after_the_hand_over_the_reflex_is_armed_again():
    """The reflex is idle after the hand-over, and a second push whose capture point leaves
    the new polygon starts a second capture step (one from the split stance rarely saves
    the robot: see the README)."""
    scenario = push_scenario("standing", "forward", 50.0, stabilizer=True, settle=4.0)
    scenario.disturbances.append(Disturbance(start=5.0, end=5.1, body="waist", force=[1000.0, 0.0, 0.0]))
    result = simulate(MakeHumanoidDiagram(scenario))
    t, phase = result.log["t"], result.log["capture_step_state"][:, CaptureStepState.column("phase")]
    swings = t[1:][np.diff((phase == 1).astype(int)) == 1]
    assert len(swings) == 2 and swings[0] < 1.7 and 5.0 < swings[1] < 6.0, swings
    assert phase[(t > 3.9) & (t < 5.0)].max() == 0, "idle between the two pushes"


@pytest.mark.slow
def test_after_the_hand_over_the_operator_drives_the_robot_from_its_new_stance():
    """A capture step in CS puts the left foot 31 cm ahead; the CoM settles 40 % of the
    way from the front foot (``step.settle_fraction``), and after the hand-over (LBS, the
    nearer, front foot designated) the operator lifts the rear foot: r_ref moves onto the
    front foot (the lift waits meanwhile), LBS -> LS, and the rear foot rises while the
    front foot stands still. The waist came down after the step (the crouch), so the rear
    leg still reaches its sole with the CoM over the front foot: the rear foot neither
    slides nor lifts before LS."""
    scenario = push_scenario("standing", "forward", 45.0, stabilizer=True, settle=12.0)
    scenario.operator = [OperatorEntry(start=4.5, end=13.5, target="right_foot", mode="translate",
                                       lever=[0.0, 0.0, 1.0])]
    result = simulate(MakeHumanoidDiagram(scenario))
    assert not result.fell, result.fall_reason
    log = result.log
    assert log["p_l_sole"][-1][0] - log["p_r_sole"][-1][0] > 0.25, "the left foot ahead"
    states = [s for i, s in enumerate(log["support_state"]) if i == 0 or s != log["support_state"][i - 1]]
    assert states == ["CS", "RS", "CS", "LBS", "LS"], states   # RS: the capture step swings the left foot
    after = log["t"] > 4.0
    p_l = log["p_l_sole"][after]
    assert np.max(np.abs(p_l - p_l[0])) < 0.003, "the support foot did not move"
    before_ls = after & (log["support_state"] == "LBS")
    p_r = log["p_r_sole"][before_ls]
    assert np.max(np.abs(p_r - p_r[0])) < 0.005, "the rear foot waited on the ground for LS"
    # the rear foot, 31 cm behind, rises until its ankle pitch meets the RMC's joint wall
    assert log["p_r_sole"][-1][2] > 0.04, "the rear foot is up"
    ankle = JOINT_NAMES.index("r_ankle_pitch")
    assert log["q_ref"][:, ankle].min() >= -1.2 + 0.05 - 1e-6, "and its ankle stayed inside its margin"
    np.testing.assert_allclose(log["r_ref"][-1][:2], log["com_ref"][-1][:2], atol=0.01)


@pytest.mark.slow
def test_the_swing_leg_fed_its_command_velocity_catches_a_cs_lateral_push_of_1_5_times_the_unstabilized_limit():
    """62 N s along +y in CS, 1.5 x the 41.2 N s the unstabilized robot survives (it
    falls at 42 N s): the left foot, fed its command's velocity (``swing_feedforward``),
    lands within 1 cm of its target 28 cm out and the robot stands. Without the
    feed-forward the leg lags its command by 50 ms, touches down short and the robot
    falls over it, with the 0.2 s swing as with a 0.3 s one."""
    assert not survives("standing", "lateral", 42.0, stabilizer=False)[0]
    ok, result = survives("standing", "lateral", 62.0, stabilizer=True)
    assert ok, result.fall_reason
    log = result.log
    assert stepped_side(log) == 0
    landed = np.argmax(log["capture_step_state"][:, CaptureStepState.column("phase")] == LANDED)
    target = log["capture_step_state"][landed, 6:8]
    np.testing.assert_allclose(log["p_l_sole"][landed][:2], target, atol=0.01)
    assert log["p_l_sole"][-1][1] - log["p_l_sole"][0][1] > 0.26
    assert abs(log["p_l_sole"][-1][2]) < 0.005
    for swing in ({}, {"swing_time": 0.3, "swing_height": 0.04}):
        _, _, fell = first_swing_and_recovery("standing", "lateral", 62.0, swing_feedforward=False, **swing)
        assert fell, swing


@pytest.mark.slow
def test_a_step_to_the_side_reaches_farther_and_swings_higher_and_catches_72_n_s():
    """72 N s along +y in CS, beyond the limit with narrower, lower steps to the side
    (68.4 N s): the left foot steps across
    the stance sole, which lets it reach 52 cm from the right sole's centre (45 cm along
    it, ``step.max_width``) and swing 3.5 cm high (``step.swing_height_side``). It touches down
    late in its swing, more than 0.5 m from the right foot, and the ZMP is back within
    1.5 s (1.19 s). Held to 45 cm the step lands 46 cm out and the robot falls over it;
    swung 2 cm high, the body's roll over the right foot brings the sole down on its edge
    at mid-swing, 13 cm short of its plan, and the robot falls."""
    g = StabilizerGains()

    def run(**gains):
        return survives(_with_gains("standing", **gains), "lateral", 72.0, stabilizer=True)

    ok, result = run()
    assert ok, result.fall_reason
    swing_time, side, i = _first_step(result)
    assert side == 0 and swing_time > 0.75 * g.step.swing_time
    assert result.log["p_l_sole"][i, 1] - result.log["p_r_sole"][i, 1] > 0.5
    assert zmp_recovery_time(result, 1.6) < RECOVERY_TARGET
    ok, _ = run(max_width=g.step.max_length)
    assert not ok
    ok, low = run(swing_height_side=g.step.swing_height)
    assert not ok
    swing_time, _, i = _first_step(low)
    assert swing_time < 0.6 * g.step.swing_time
    assert low.log["p_l_sole"][i, 1] - low.log["p_r_sole"][i, 1] < 0.42
    assert zmp_recovery_time(low, 1.6) > 2.0


@pytest.mark.slow
def test_a_lateral_push_just_past_the_ankles_on_the_slope_is_stepped_out_not_ridden_out():
    """35 N s along +y on the 3 deg lateral slope, pushed at t = 4 s: the capture point
    comes within 6 cm of the left sole's outer edge (``step.early_margin_side``) while far
    from the reference ZMP (a push, ``step.early_push``): the left foot steps out and the
    ZMP is back within 1 s. With a 4 cm margin the robot rides it out on the left sole's
    edge, the right foot up, rocks back onto the right foot and is back after 1.52 s."""
    def run(**gains):
        scenario = push_scenario(_with_gains(sloped("standing", 3.0), **gains), "lateral", 35.0,
                                 stabilizer=True, push_start=4.0)
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        return result, bool(np.any(result.log["capture_step_state"][:, CaptureStepState.column("phase")] != 0))

    stepped, took_step = run()
    assert took_step and zmp_recovery_time(stepped, 4.1) < RECOVERY_TARGET
    ridden, took_step = run(early_margin_side=0.04)
    assert not took_step
    assert np.max(ridden.log["p_r_sole"][:, 2] - ridden.log["p_r_sole"][0, 2]) > 0.01, "the right foot came up"
    assert zmp_recovery_time(stepped, 4.1) < zmp_recovery_time(ridden, 4.1) - 0.25


@pytest.mark.slow
def test_a_capture_step_never_commands_a_joint_beyond_its_position_limits():
    """64 N s toward the free foot in LS: the swing hip's roll is commanded onto its limit
    by law 6's position limit for several ticks and never beyond it, and neither is any
    other joint command."""
    scenario = push_scenario("experiment1", "lateral_right", 64.0, stabilizer=True)
    station = MakeHumanoidDiagram(scenario)
    result = simulate(station)
    assert not result.fell, result.fall_reason
    stepped_side(result.log)
    lower, upper = joint_position_limits(station.plant)
    q_cmd = result.log["q_cmd"]
    assert np.all(q_cmd >= lower - 1e-12) and np.all(q_cmd <= upper + 1e-12)
    at_limit = np.isclose(q_cmd, lower, rtol=0, atol=1e-9) | np.isclose(q_cmd, upper, rtol=0, atol=1e-9)
    assert at_limit.any(), "the swing did reach a limit"


def _leg_clearance(station, log) -> float:
    """The least clearance (m) between the two legs' collision capsules (thigh, shank;
    ``models/make_humanoid``) over the run, from the measured joint positions and waist
    pose; negative where they press into each other."""
    from pydrake.math import RollPitchYaw, RotationMatrix

    from models.make_humanoid import SHANK_RADIUS, THIGH_RADIUS
    plant = station.plant
    context = plant.CreateDefaultContext()
    s = np.linspace(0.0, 1.0, 25)
    least = np.inf
    for i in range(0, len(log["t"]), 2):
        q = np.r_[RotationMatrix(RollPitchYaw(log["rpy_waist"][i])).ToQuaternion().wxyz(), log["p_waist"][i],
                  log["q_joints"][i]]
        plant.SetPositions(context, q)
        axes = {}
        for side in "lr":
            p = [plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(f"{side}_{n}")).translation()
                 for n in ("thigh", "shank", "ankle_link")]
            for a, b, r, name in ((p[0], p[1], THIGH_RADIUS, "thigh"), (p[1], p[2], SHANK_RADIUS, "shank")):
                u = (b - a) / np.linalg.norm(b - a)
                a, b = a + r * u, b - r * u
                axes[side, name] = (a + s[:, None] * (b - a), r)
        for (pl, rl) in (axes["l", "thigh"], axes["l", "shank"]):
            for (pr, rr) in (axes["r", "thigh"], axes["r", "shank"]):
                gap = np.min(np.linalg.norm(pl[:, None] - pr[None], axis=2)) - rl - rr
                least = min(least, gap)
    return least


def _soles_overlap(log, i) -> bool:
    polygons = [sole_polygon_in_world(side, log[f"p_{side[0]}_sole"][i], log[f"rpy_{side[0]}_sole"][i][2])
                for side in ("left", "right")]
    # separating axes: the edge normals of both rectangles
    for poly in polygons:
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            n = np.array([b[1] - a[1], a[0] - b[0]])
            p0, p1 = (poly_ @ n for poly_ in polygons)
            if p0.max() < p1.min() or p1.max() < p0.min():
                return False
    return True


def _right_support():
    """``experiment1`` mirrored: right support, the left foot lifted 3 cm."""
    base = load_scenario("experiment1")
    base.stance.com_over, base.stance.right_foot_lift, base.stance.left_foot_lift = "right", 0.0, 0.03
    base.supervisor.initial_state = "RS"
    return base


@pytest.mark.slow
@pytest.mark.parametrize("support", ["left", "right"])
def test_a_crossover_step_catches_a_single_support_push_toward_the_support_foot(support):
    """20 N s toward the support foot in single support (+y on the left foot, -y on the
    right): past the unstabilized limit (17.8 N s; no ordinary step can land beyond the
    support foot's outer edge, so the stabilizer without its crossover falls too). With
    it the free foot swings ahead of the support foot and across it, lands beyond its
    outer edge, and the robot stands: the soles never overlap, the legs' capsules never
    touch (8 mm apart at the closest, the thighs above the knees), every joint command
    stays within its limits. Mirrored, the same to the millimetre."""
    base, direction = ("experiment1", "lateral") if support == "left" else (_right_support(), "lateral_right")
    if support == "left":
        assert not survives(base, direction, 20.0, stabilizer=False)[0]
        scenario = push_scenario(base, direction, 20.0, stabilizer=True)
        scenario.stabilizer.step.crossover = False
        assert simulate(MakeHumanoidDiagram(scenario)).fell
    scenario = push_scenario(base, direction, 20.0, stabilizer=True)
    station = MakeHumanoidDiagram(scenario)
    result = simulate(station)
    assert not result.fell, result.fall_reason
    log = result.log
    free = "right" if support == "left" else "left"
    assert stepped_side(log) == (1 if free == "right" else 0)
    assert np.any(log["capture_step_state"][:, CaptureStepState.column("crossover")] == 1), "a crossover"
    p_support, p_free = log[f"p_{support[0]}_sole"][-1], log[f"p_{free[0]}_sole"][-1]
    outward = 1.0 if support == "left" else -1.0
    assert outward * (p_free[1] - p_support[1]) > 0.05, "the free foot stands beyond the support foot"
    assert p_free[0] - p_support[0] > SOLE_X[1] - SOLE_X[0], "ahead of it, clear of its toe"
    assert abs(p_free[2]) < 0.005
    assert not any(_soles_overlap(log, i) for i in range(len(log["t"])))
    assert _leg_clearance(station, log) > 0.0
    lower, upper = joint_position_limits(station.plant)
    assert np.all(log["q_cmd"] >= lower - 1e-12) and np.all(log["q_cmd"] <= upper + 1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("impulse", [17.0, 17.25])
def test_a_small_crossover_settles_sooner_and_the_zmp_is_back_within_1_5_s(impulse):
    """17-17.25 N s toward the support foot in LS (60 % of the stabilized limit): a
    crossover step, whose stance is narrow, its rest point 7 cm from the soles' midpoint.
    Its waist path settles in about 0.6 s, not the nominal 1 s of a 20 cm path
    (``step.settle_distance``), and the ZMP is back within 10 mm 1.30 s after the push
    (1.56 s with a fixed 1 s settle). At 17 N s the capture point stops 1.2 cm inside
    the support sole's outer edge: with the crossover starting 1 cm inside it, the push
    is ridden out on the edge and the ZMP back in 1.60 s."""
    scenario = push_scenario("experiment1", "lateral", impulse, stabilizer=True)
    result = simulate(MakeHumanoidDiagram(scenario))
    assert not result.fell, result.fall_reason
    step_state = result.log["capture_step_state"]
    landed = step_state[:, 0] == LANDED
    assert np.any(step_state[:, CaptureStepState.column("crossover")] == 1) and np.any(landed), "a crossover"
    settle = step_state[landed][0, CaptureStepState.column("settle_time")]
    assert settle < 0.75 * scenario.stabilizer.step.settle_time, settle
    assert zmp_recovery_time(result, 1.6) < RECOVERY_TARGET


def _no_dcm_feedback(scenario):
    scenario.stabilizer.dcm.enabled = False
    return scenario


def _far_lean_off(scenario):
    scenario.stabilizer.step.crossover_lean_far = 1e-9
    return scenario


@pytest.mark.slow
def test_a_far_crossover_leans_farther_ahead_and_the_zmp_is_back_within_1_5_s():
    """19 N s toward the support foot in LS: the crossover's plan lies about 16 cm across
    the support sole, where the crossed foot cannot go (it lands about 9 cm across), and
    the waist leans up to ``crossover_lean_far`` farther ahead over the swing
    (``crossover_far``, ``crossover_far_span``), so that the capture point follows the
    crossed foot's sole forward instead of sliding out behind it: the waist goes 12 mm
    farther ahead than with the fixed ``crossover_lean`` only, and the ZMP is back within
    10 mm 1.23 s after the push (1.30 s without). At 17 N s the plan passes
    ``crossover_far`` only while the push acts: the waist moves a few mm farther, and the
    ZMP is back as soon."""
    def run(scenario):
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        assert np.any(result.log["capture_step_state"][:, CaptureStepState.column("crossover")] == 1), "a crossover"
        t = result.log["t"]
        return float(result.log["p_waist"][(t > 1.6) & (t < 2.6), 0].max()), zmp_recovery_time(result, 1.6)

    waist_leaning, leaning = run(push_scenario("experiment1", "lateral", 19.0, stabilizer=True))
    waist_plain, plain = run(_far_lean_off(push_scenario("experiment1", "lateral", 19.0, stabilizer=True)))
    assert waist_leaning > waist_plain + 0.006, (waist_leaning, waist_plain)
    assert leaning < RECOVERY_TARGET and leaning <= plain, (leaning, plain)
    small = [simulate(MakeHumanoidDiagram(s))
             for s in (push_scenario("experiment1", "lateral", 17.0, stabilizer=True),
                       _far_lean_off(push_scenario("experiment1", "lateral", 17.0, stabilizer=True)))]
    assert np.abs(small[0].log["p_waist"] - small[1].log["p_waist"]).max() < 0.005
    assert abs(zmp_recovery_time(small[0], 1.6) - zmp_recovery_time(small[1], 1.6)) < 0.05


def _no_follow_up(scenario):
    scenario.stabilizer.step.follow_step = False
    return scenario


@pytest.mark.slow
def test_a_far_crossover_catches_22_n_s_toward_the_support_foot():
    """22 N s toward the support foot in LS, without the follow-up step: the crossover
    whose waist leans only the fixed ``crossover_lean`` falls; with the lean growing with
    the plan the robot stands crossed (up to 22.5 N s)."""
    result = simulate(MakeHumanoidDiagram(_no_follow_up(push_scenario("experiment1", "lateral", 22.0,
                                                                      stabilizer=True))))
    assert not result.fell, result.fall_reason
    assert np.any(result.log["capture_step_state"][:, CaptureStepState.column("crossover")] == 1), "a crossover"
    assert not np.any(result.log["capture_step_state"][:, CaptureStepState.column("follow")] > 0), "no follow-up step"
    assert simulate(MakeHumanoidDiagram(_far_lean_off(_no_follow_up(
        push_scenario("experiment1", "lateral", 22.0, stabilizer=True))))).fell


@pytest.mark.slow
def test_after_a_follow_up_step_the_dcm_feedback_stops_the_rocking_within_1_5_s():
    """22.5 N s toward the support foot in LS (80 % of the stabilized limit, 28.1 N s): a
    crossover and its follow-up step leave a wide diagonal stance, on which the body
    rocks from foot to foot, each sole rolling on its edge in turn. Once the step's
    planned path is at rest, the soles' CoPs add up to the ZMP that drives the measured
    capture point onto the reference (law 4's DCM feedback): the ZMP is back within
    10 mm 1.27 s after the push (1.45 s with the CoM settled in the middle of the soles,
    ``follow_settle_fraction`` 0.5); without it, with only law 2's slow ZMP control, 1.96 s."""
    scenario = push_scenario("experiment1", "lateral", 22.5, stabilizer=True)
    with_feedback = simulate(MakeHumanoidDiagram(scenario))
    without = simulate(MakeHumanoidDiagram(_no_dcm_feedback(push_scenario("experiment1", "lateral", 22.5,
                                                                          stabilizer=True))))
    for result in (with_feedback, without):
        assert not result.fell, result.fall_reason
        assert np.any(result.log["capture_step_state"][:, CaptureStepState.column("follow")] == 2), "a follow-up step"
    assert np.any(with_feedback.log["dcm_feedback"] == 1) and not np.any(without.log["dcm_feedback"] == 1)
    assert zmp_recovery_time(with_feedback, 1.6) < RECOVERY_TARGET < zmp_recovery_time(without, 1.6)


def _one_foot_after_the_follow_up(result):
    """Seconds, after the follow-up step's touchdown, during which one foot carries the robot alone."""
    log = result.log
    t, step = log["t"], log["capture_step_state"]
    after = t > t[int(np.argmax(step[:, CaptureStepState.column("follow")] == 2))]
    one = (log["fz_l"] < 20.0) | (log["fz_r"] < 20.0)
    return float(np.sum(after & one) * (t[1] - t[0]))


@pytest.mark.slow
def test_the_follow_up_foot_comes_down_softly_and_the_zmp_is_back_within_1_5_s():
    """LS, 25 N s toward the support foot: a crossover, then a follow-up step. Its swing
    comes down from its 6 cm apex on sin^2 (``follow_soft_landing``), with no vertical
    speed relative to the body at its end: the foot lands with about 1.1 kN, the body
    does not pitch back, and the ZMP is back within 1.5 s (1.31 s). On sin the foot lands
    with 1.3 kN, the body pitches back 0.4 deg, and the ZMP is back after 1.54 s."""
    def run(soft, height):
        scenario = push_scenario("experiment1", "lateral", 25.0, stabilizer=True)
        scenario.stabilizer.step.follow_soft_landing = soft
        scenario.stabilizer.step.follow_height = height
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        log = result.log
        t, step = log["t"], log["capture_step_state"]
        down = np.flatnonzero(step[:, CaptureStepState.column("follow")] == 2)
        assert len(down), "a follow-up step"
        window = (t >= t[down[0]] - 0.05) & (t <= t[down[0]] + 0.1)
        side = "lr"[int(step[down[0], CaptureStepState.column("side")])]
        impact = float(np.max(log[f"fz_{side}"][window]))
        pitched_back = -np.degrees(np.min(log["rpy_waist"][window, 1]))
        return impact, pitched_back, zmp_recovery_time(result, 1.6)

    gains = StabilizerGains()
    impact, pitched_back, recovery = run(gains.step.follow_soft_landing, gains.step.follow_height)
    hard_impact, hard_pitch, hard_recovery = run(False, gains.step.follow_height)
    assert impact < hard_impact and pitched_back < 0.5 * hard_pitch, (impact, hard_impact, pitched_back, hard_pitch)
    assert recovery < RECOVERY_TARGET and recovery < hard_recovery - 0.15, (recovery, hard_recovery)


@pytest.mark.slow
def test_a_follow_up_step_starts_with_the_capture_point_just_inside_the_crossed_stance():
    """LS, 21 N s toward the support foot: after the crossover the capture point stays
    1-2 cm inside the hull of both soles while the support foot is off the ground and the
    body, rolled over the crossed foot, comes back only slowly. Stepping out once it is
    less than ``follow_margin`` (1.5 cm) inside, the ZMP is back within 1.5 s (1.27 s);
    waiting for it to leave the hull, no follow-up step comes, and 1.84 s."""
    def run(margin):
        scenario = push_scenario("experiment1", "lateral", 21.0, stabilizer=True)
        scenario.stabilizer.step.follow_margin = margin
        result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        return bool(np.any(result.log["capture_step_state"][:, CaptureStepState.column("follow")] == 2)), zmp_recovery_time(result, 1.6)

    followed, recovery = run(StabilizerGains().step.follow_margin)
    assert followed and recovery < RECOVERY_TARGET
    waited, late = run(1e-6)
    assert not waited and late > recovery + 0.3, (recovery, late)


@pytest.mark.slow
def test_after_a_follow_up_step_the_com_settles_near_the_foot_it_stands_on():
    """27 N s toward the support foot in LS: the follow-up foot lands under the capture
    point, the body rolled 17 deg toward it and the crossed foot in the air. Carrying the
    CoM from there to the middle of the two soles (0.5), a plan made for two feet, asks
    the one loaded sole for a ZMP beyond its heel: the body rocks over to the crossed foot
    and back, on one foot for 0.9 s, and the ZMP is back within 10 mm only after 2.1 s.
    Settling at the point of the line between the sole centres nearest the rest point
    (``follow_settle_fraction`` 0.1 of it from the end), 0.46 s and 1.48 s."""
    results = {}
    for fraction in (0.1, 0.5):
        scenario = push_scenario("experiment1", "lateral", 27.0, stabilizer=True)
        scenario.stabilizer.step.follow_settle_fraction = fraction
        results[fraction] = result = simulate(MakeHumanoidDiagram(scenario))
        assert not result.fell, result.fall_reason
        assert np.any(result.log["capture_step_state"][:, CaptureStepState.column("follow")] == 2), "a follow-up step"
    near, middle = results[0.1], results[0.5]
    assert _one_foot_after_the_follow_up(near) < min(0.7, 0.6 * _one_foot_after_the_follow_up(middle))
    assert zmp_recovery_time(near, 1.6) < zmp_recovery_time(middle, 1.6) - 0.4
    # the CoM at rest on the line between the sole centres, the follow-up (left) foot's end
    log = near.log
    p_WS = {"left": log["p_l_sole"][-1], "right": log["p_r_sole"][-1]}
    R_WS = {s: rot_z(log[f"rpy_{s[0]}_sole"][-1, 2]) for s in ("left", "right")}
    c_l, c_r = (sole_centre(s, p_WS[s], R_WS[s]) for s in ("left", "right"))
    along = (log["com"][-1, :2] - c_l) @ (c_r - c_l) / ((c_r - c_l) @ (c_r - c_l))
    assert 0.05 < along < 0.35, along
    assert min(log["fz_l"][-1], log["fz_r"][-1]) > 100.0


@pytest.mark.slow
@pytest.mark.parametrize("impulse", [23.0, 26.0, 28.0])
def test_a_follow_up_step_uncrosses_the_legs_and_catches_a_push_toward_the_support_foot(impulse):
    """23, 26 and 28 N s toward the support foot in LS (1.29, 1.46 and 1.57 x the
    unstabilized limit, 17.8 N s; at 23 N s the capture point hovers 2-8 mm outside the
    crossed stance while the support foot is up, and a trigger 2 cm outside never fires;
    at 28 N s the crossed foot slides toward the follow-up foot's path, whose back-off
    grows with it, and the follow-up swing's apex must be 6 cm): the
    crossed foot lands about 9 cm across and the capture point is still beyond its outer
    edge; the body tips over it and lifts the support foot, which then steps out beyond
    the crossed foot (capture_step, rule 4b). The legs end uncrossed, the left foot to the
    left of the right one; the soles never overlap, the legs' capsules never touch, every
    joint command stays within its limits; and both feet carry the robot at the end.
    Without the follow-up step the robot falls over the crossed foot."""
    scenario = push_scenario("experiment1", "lateral", impulse, stabilizer=True)
    station = MakeHumanoidDiagram(scenario)
    result = simulate(station)
    assert not result.fell, result.fall_reason
    log = result.log
    step = log["capture_step_state"]
    assert np.any(step[:, CaptureStepState.column("crossover")] == 1), "a crossover"
    assert np.any(step[:, CaptureStepState.column("follow")] == 2), "a follow-up step"
    p_left, p_right = log["p_l_sole"][-1], log["p_r_sole"][-1]
    assert p_left[1] - p_right[1] > 0.15, "uncrossed: the left foot beside the right one, on its left"
    assert abs(p_left[2]) < 0.005 and abs(p_right[2]) < 0.005
    assert min(log["fz_l"][-1], log["fz_r"][-1]) > 100.0
    assert not any(_soles_overlap(log, i) for i in range(len(log["t"])))
    assert _leg_clearance(station, log) > 0.0
    lower, upper = joint_position_limits(station.plant)
    assert np.all(log["q_cmd"] >= lower - 1e-12) and np.all(log["q_cmd"] <= upper + 1e-12)
    assert simulate(MakeHumanoidDiagram(_no_follow_up(push_scenario("experiment1", "lateral", impulse,
                                                                     stabilizer=True)))).fell


def _rocking(result):
    """(seconds off the ground, peak force (N) after the first 0.1 s) of the sole that did
    not step, over the 2 s after touchdown."""
    log = result.log
    t, step = log["t"], log["capture_step_state"]
    touchdown = int(np.argmax(step[:, CaptureStepState.column("phase")] == LANDED))
    stance = "lr"[1 - int(step[touchdown, CaptureStepState.column("side")])]
    fz = log[f"fz_{stance}"]
    after = (t > t[touchdown]) & (t < t[touchdown] + 2.0)
    return float(np.sum(after & (fz < 20.0)) * (t[1] - t[0])), float(fz[after & (t > t[touchdown] + 0.1)].max())


@pytest.mark.slow
def test_after_a_big_step_the_lifted_foot_reaches_down_to_its_ground():
    """78 N s along +y in CS (91 % of the stabilized limit): the body lands rolled on the
    stepping foot's outer edge and the other foot is lifted for about 0.75 s. Reaching
    down to its ground (``step.reach_down``), that foot comes down with 0.83 kN and the ZMP
    is back within 1.5 s (1.38 s); held where it was, it is dropped onto the ground by
    the body's roll with 1.13 kN."""
    ok, result = survives("standing", "lateral", 78.0, stabilizer=True)
    assert ok, result.fall_reason
    off, peak = _rocking(result)
    assert off < 0.88 and peak < 1000.0, (off, peak)
    assert zmp_recovery_time(result, 1.6) < RECOVERY_TARGET
    scenario = push_scenario("standing", "lateral", 78.0, stabilizer=True)
    scenario.stabilizer.step.reach_down = 1e-9
    without = simulate(MakeHumanoidDiagram(scenario))
    assert not without.fell
    off_without, peak_without = _rocking(without)
    assert peak_without > 1.25 * peak, (off_without, peak_without, peak)


def _leg_command_reversals(result):
    """Ticks after touchdown at which a leg joint's commanded velocity reverses between
    two ticks that both exceed 3 rad/s (half the joints' velocity limit): chatter."""
    log = result.log
    dq = np.diff(log["q_cmd"][:, :12], axis=0) / np.diff(log["t"])[:, None]
    reversing = (np.sign(dq[1:]) != np.sign(dq[:-1])) & (np.abs(dq[1:]) > 3.0) & (np.abs(dq[:-1]) > 3.0)
    landed = log["capture_step_state"][2:, CaptureStepState.column("phase")] >= LANDED
    return int(reversing[landed].sum())


@pytest.mark.slow
def test_a_lifted_sole_reaching_down_onto_its_edge_does_not_chatter():
    """26 N s toward the support foot in LS, the CoM carried to the middle of the soles
    after the follow-up step (``follow_settle_fraction`` 0.5) and that foot landing hard
    (``follow_soft_landing`` off; by default the CoM settles near the follow-up foot, the
    foot comes down softly, and the body does not rock here): the body rocks and lifts the
    left foot 6-8 mm; reaching down, it touches on its edge with its origin still 6 mm
    up. Switched off at once when that sole passes ``contact_force``, the lowering (4 mm)
    comes and goes every other tick and the knee's command reverses at its 6 rad/s limit
    15 times in 0.3 s; followed with ``step.reach_time`` (20 ms), 3 times."""
    def run(reach_time):
        scenario = push_scenario("experiment1", "lateral", 26.0, stabilizer=True)
        scenario.stabilizer.step.follow_settle_fraction = 0.5
        scenario.stabilizer.step.follow_soft_landing = False
        scenario.stabilizer.step.reach_time = reach_time
        return simulate(MakeHumanoidDiagram(scenario))

    smooth, switched = run(StabilizerGains().step.reach_time), run(1e-6)   # 1 us: at once
    for result in (smooth, switched):
        assert not result.fell, result.fall_reason
    assert _leg_command_reversals(smooth) <= 4
    assert _leg_command_reversals(switched) > 4 * max(_leg_command_reversals(smooth), 1)


@pytest.mark.slow
def test_a_crossover_catches_a_push_while_the_operator_drives_the_free_foot():
    """Experiment 1 as the operator runs it, pushed 20 N s along +y at t = 8 s while the
    right foot is driven back behind the support foot: the crossover brings it ahead and
    across, the robot stands, and the stance is handed over (LBS)."""
    scenario = load_scenario("experiment1")
    scenario.disturbances = [Disturbance(start=8.0, end=8.1, body="waist", force=[0.0, 200.0, 0.0])]
    scenario.duration = 11.5
    result = simulate(MakeHumanoidDiagram(scenario))
    assert not result.fell, result.fall_reason
    log = result.log
    at_push = np.searchsorted(log["t"], 8.0)
    assert log["p_r_sole"][at_push][0] < log["p_l_sole"][at_push][0], "the right foot was behind"
    assert np.any(log["capture_step_state"][:, CaptureStepState.column("crossover")] == 1)
    assert log["p_r_sole"][-1][1] > log["p_l_sole"][-1][1] + 0.05
    assert log["support_state"][-1] == "LBS"
