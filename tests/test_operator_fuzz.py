"""The operator fuzz library: its log checks on small synthetic logs (each cause must and
must not trigger), its random timelines (deterministic, within the scenario contract,
biased toward foot plans), and a handful of campaign seeds in closed loop (slow)."""
import dataclasses
import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw

from diagrams.operator_fuzz import (CAUSES, FuzzLimits, MAX_SEGMENT, MIN_SEGMENT, STARTS, centre_distance,
                                    check_log, distance_outside, find_failures, model_limits, random_timeline,
                                    rotation_matrices, run_one, scenario_yaml, shift_rate, sole_corners_in_world,
                                    start_scenario)
from diagrams import operator_fuzz
from diagrams.scenario import load_scenario
from systems.stepping.capture_step import CaptureStepState
from systems.humanoid_model import HALF_SITTING, JOINT_NAMES, joint_vector, sole_corners
from systems.operator.joystick import TARGETS
from models.robot_description import HUMANOID, JVRC1

WEIGHT = 58.0 * 9.81   # N
DT = 0.005             # s, the log's sample period
ANKLE_Y = 0.095        # m, the soles' y in the standard stance


@pytest.fixture(scope="module")
def limits() -> FuzzLimits:
    return model_limits()


def synthetic_log(duration: float = 2.0, *, state: str = "CS") -> dict:
    """A log of the robot standing still for ``duration`` s: half-sitting, soles flat at
    y = +-0.095 m, the weight on the support feet of ``state`` (CS: shared, LS: all on the
    left with the right sole 3 cm up), the ZMP at the support's centre."""
    t = np.arange(1, int(round(duration / DT)) + 1) * DT
    n = len(t)
    p_l, p_r = np.tile([0.0, ANKLE_Y, 0.0], (n, 1)), np.tile([0.0, -ANKLE_Y, 0.0], (n, 1))
    if state == "LS":
        p_r[:, 2] = 0.03
        fz_l, fz_r, zmp = np.full(n, WEIGHT), np.zeros(n), np.tile([0.0125, 0.085], (n, 1))
    else:
        fz_l, fz_r, zmp = np.full(n, WEIGHT / 2), np.full(n, WEIGHT / 2), np.tile([0.0125, 0.0], (n, 1))
    return {"t": t, "fz_l": fz_l, "fz_r": fz_r, "zmp": zmp, "com": np.c_[zmp, np.full(n, 0.7)],
            "p_l_sole": p_l, "p_r_sole": p_r, "rpy_l_sole": np.zeros((n, 3)), "rpy_r_sole": np.zeros((n, 3)),
            "p_waist": np.tile([0.0, 0.0, 0.7275], (n, 1)), "rpy_waist": np.zeros((n, 3)),
            "support_state": np.array([state] * n),
            "q_joints": np.tile(joint_vector(HALF_SITTING), (n, 1)),
            "capture_step_state": np.zeros((n, CaptureStepState.SIZE))}


def after(log: dict, t: float) -> np.ndarray:
    return log["t"] >= t - 1e-9


# ------------------------------------------------------------------ check_log

def test_still_robot_is_clean_in_both_stances(limits):
    assert check_log(synthetic_log(state="CS"), limits=limits) == []
    assert check_log(synthetic_log(state="LS"), limits=limits) == []


def test_fell_from_the_flag_or_the_waist(limits):
    assert check_log(synthetic_log(), limits=limits, fell=True) == ["fell"]
    low = synthetic_log()
    low["p_waist"][after(low, 1.0), 2] = 0.40          # below the 0.45 m criterion
    assert check_log(low, limits=limits) == ["fell"]
    tilted = synthetic_log()
    tilted["rpy_waist"][after(tilted, 1.0), 1] = math.radians(35)   # beyond 30 deg
    assert check_log(tilted, limits=limits) == ["fell"]
    leaning = synthetic_log()
    leaning["rpy_waist"][after(leaning, 1.0), 1] = math.radians(20)
    assert check_log(leaning, limits=limits) == []


def test_nan_in_a_state_signal(limits):
    log = synthetic_log()
    log["com"][after(log, 1.0), 0] = np.nan
    failures = find_failures(log, limits=limits)
    assert [f.cause for f in failures] == ["nan"]
    assert failures[0].t == pytest.approx(1.0) and "com" in failures[0].detail


def test_zmp_nan_with_the_feet_loaded_is_nan_without_load_is_flight(limits):
    loaded = synthetic_log()
    loaded["zmp"][after(loaded, 1.0)] = np.nan
    assert check_log(loaded, limits=limits) == ["nan"]
    airborne = synthetic_log()
    airborne["zmp"][after(airborne, 1.0)] = np.nan       # what FootSensors gives without load
    airborne["fz_l"][after(airborne, 1.0)] = 0.0
    airborne["fz_r"][after(airborne, 1.0)] = 0.0
    assert check_log(airborne, limits=limits) == ["flight"]
    feet_touching = synthetic_log()                       # both feet up, pressing on each other
    touching = after(feet_touching, 1.0)
    feet_touching["zmp"][touching] = np.nan
    feet_touching["fz_l"][touching], feet_touching["fz_r"][touching] = -139.0, 139.0
    assert check_log(feet_touching, limits=limits) == ["flight"]


def test_flight_needs_both_soles_unloaded_after_the_first_half_second(limits):
    log = synthetic_log()
    log["fz_l"][after(log, 1.0)] = 0.0
    log["fz_r"][after(log, 1.0)] = 0.0
    failures = find_failures(log, limits=limits)
    assert [f.cause for f in failures] == ["flight"] and failures[0].t == pytest.approx(1.0)
    settling = synthetic_log()
    early = settling["t"] < 0.2                          # the first contacts, before 0.5 s
    settling["fz_l"][early] = settling["fz_r"][early] = 0.0
    assert check_log(settling, limits=limits) == []
    light = synthetic_log()
    light["fz_l"][after(light, 1.0)] = 3.0               # below 5 N, but the right one carries
    light["fz_r"][after(light, 1.0)] = WEIGHT - 3.0
    light["zmp"][after(light, 1.0)] = [0.0125, -0.085]   # at the right sole's centre
    assert check_log(light, limits=limits) == []


def test_support_foot_rising_while_loaded_is_loaded_foot_lifted(limits):
    log = synthetic_log(state="LS")
    rising = after(log, 1.0)
    log["p_l_sole"][rising, 2] = np.minimum(0.02, 0.05 * (log["t"][rising] - 1.0))   # 5 cm/s up
    failures = find_failures(log, limits=limits)
    assert "loaded_foot_lifted" in [f.cause for f in failures]
    lifted = next(f for f in failures if f.cause == "loaded_foot_lifted")
    assert 1.0 < lifted.t < 1.15 and "left" in lifted.detail


def test_small_rise_of_a_support_foot_is_clean(limits):
    log = synthetic_log()
    log["p_r_sole"][after(log, 1.0), 2] = 0.003          # 3 mm: the sole's compliance, not a lift
    assert check_log(log, limits=limits) == []


def test_normal_lift_after_lbs_to_ls_is_clean(limits):
    """LBS: the right foot unloads (the CoM over the left sole), then LS and only then it
    rises: not a support foot any more."""
    log = synthetic_log(duration=3.0)
    t = log["t"]
    log["support_state"] = np.where(t < 1.0, "LBS", "LS")
    share = np.clip((1.0 - t) / 0.5, 0.0, 0.5)           # the right foot's share drops to 0 at 1 s
    log["fz_r"], log["fz_l"] = WEIGHT * share, WEIGHT * (1 - share)
    log["zmp"][:, 1] = 0.085 * (1 - 2 * share)
    log["p_r_sole"][:, 2] = np.clip(0.05 * (t - 1.0), 0.0, 0.05)
    assert check_log(log, limits=limits) == []


def test_bounce_after_touchdown_is_loaded_foot_lifted(limits):
    """LS -> LBS at touchdown (the right foot loaded past 50 N), then the foot bounces 8 mm
    off the ground: the supervisor's support foot left the ground."""
    log = synthetic_log(duration=3.0, state="LS")
    t = log["t"]
    down = t >= 1.0
    log["p_r_sole"][down, 2] = 0.0
    log["support_state"] = np.where(down, "LBS", "LS")
    log["fz_r"] = np.where((t >= 1.0) & (t < 1.2), 80.0, 0.0)
    log["fz_l"] = WEIGHT - log["fz_r"]
    log["p_r_sole"][t >= 1.2, 2] = 0.008
    assert check_log(log, limits=limits) == ["loaded_foot_lifted"]


def test_support_foot_rolled_onto_its_edge_is_not_lifted(limits):
    """The sole origin rises 6 mm as the left sole rolls 0.1 rad about its outer edge, which
    stays on the ground: no lift (the ZMP on that edge is within the sole)."""
    log = synthetic_log(state="LS")
    rolled = after(log, 1.0)
    y_edge = sole_corners("left")[:, 1].max()            # 6 cm left of the ankle
    roll = -0.1                                           # the inner side rises
    log["rpy_l_sole"][rolled, 0] = roll
    log["p_l_sole"][rolled, 1] = ANKLE_Y + y_edge - y_edge * math.cos(roll)
    log["p_l_sole"][rolled, 2] = -y_edge * math.sin(roll)         # 6.0 mm
    log["zmp"][rolled] = [0.0125, ANKLE_Y + y_edge - 0.001]
    assert log["p_l_sole"][-1, 2] > 0.005
    assert check_log(log, limits=limits) == []


def test_foot_lift_during_a_capture_step_is_the_stabilizer_s(limits):
    log = synthetic_log()
    stepping = after(log, 1.0)
    log["capture_step_state"][stepping, CaptureStepState.column("phase")] = 1.0        # swing phase
    log["p_r_sole"][stepping, 2] = 0.02
    log["fz_r"][stepping] = 0.0
    log["fz_l"][stepping] = WEIGHT
    log["zmp"][stepping] = [0.0125, 0.085]
    assert check_log(log, limits=limits) == []


def test_zmp_2cm_outside_the_single_support_sole(limits):
    log = synthetic_log(state="LS")
    y_outer = ANKLE_Y + sole_corners("left")[:, 1].max()
    log["zmp"][after(log, 1.0)] = [0.0125, y_outer + 0.02]
    failures = find_failures(log, limits=limits)
    assert [f.cause for f in failures] == ["zmp_outside"]
    assert failures[0].t == pytest.approx(1.0) and "20.0 mm" in failures[0].detail
    inside = synthetic_log(state="LS")
    inside["zmp"][after(inside, 1.0)] = [0.0125, y_outer - 0.01]
    assert check_log(inside, limits=limits) == []
    within_tolerance = synthetic_log(state="LS")
    within_tolerance["zmp"][after(within_tolerance, 1.0)] = [0.0125, y_outer + 0.004]
    assert check_log(within_tolerance, limits=limits) == []


def test_zmp_between_the_feet_needs_both_soles_loaded(limits):
    """Between the soles (y = 0) is inside the double-support hull, outside either sole."""
    assert check_log(synthetic_log(state="CS"), limits=limits) == []
    log = synthetic_log(state="CS")
    unloaded = after(log, 1.0)
    log["fz_r"][unloaded] = 30.0                          # below the 50 N contact threshold
    log["fz_l"][unloaded] = WEIGHT - 30.0
    assert check_log(log, limits=limits) == ["zmp_outside"]
    touching = dataclasses.replace(limits, contact_force=5.0)   # the 30 N sole counts as contact
    assert check_log(log, limits=touching) == []


def test_zmp_checked_against_the_logged_sole_yaw(limits):
    """A left sole yawed 0.8 rad about its ankle: a point inside it, outside the unyawed sole."""
    log = synthetic_log(state="LS")
    log["rpy_l_sole"][:, 2] = 0.8
    c, s = math.cos(0.8), math.sin(0.8)
    toe = np.array([0.12, 0.0])                           # 12 cm ahead of the ankle, sole frame
    point = np.array([0.0, ANKLE_Y]) + [c * toe[0] - s * toe[1], s * toe[0] + c * toe[1]]
    log["zmp"][:] = point
    assert point[1] - ANKLE_Y > sole_corners("left")[:, 1].max()  # beyond the unyawed sole's edge
    assert check_log(log, limits=limits) == []
    log["rpy_l_sole"][:, 2] = 0.0
    assert check_log(log, limits=limits) == ["zmp_outside"]


def test_joint_beyond_its_model_limit(limits):
    knee = JOINT_NAMES.index("r_knee")
    assert limits.q_lower[knee] == 0.0 and limits.q_upper[knee] == pytest.approx(2.4)   # from the SDF
    log = synthetic_log()
    log["q_joints"][after(log, 1.0), knee] = -0.01        # hyperextended by 10 mrad
    failures = find_failures(log, limits=limits)
    assert [f.cause for f in failures] == ["joint_limit"] and "r_knee" in failures[0].detail
    within = synthetic_log()
    within["q_joints"][after(within, 1.0), knee] = -0.0005   # within the 1e-3 rad tolerance
    assert check_log(within, limits=limits) == []


def test_causes_are_reported_once_each_in_order(limits):
    log = synthetic_log()
    later = after(log, 1.0)
    log["fz_l"][later] = log["fz_r"][later] = 0.0
    log["zmp"][later] = np.nan
    log["q_joints"][later, JOINT_NAMES.index("neck_yaw")] = 1.0
    assert check_log(log, limits=limits, fell=True) == ["fell", "flight", "joint_limit"]
    assert set(check_log(log, limits=limits, fell=True)) <= set(CAUSES)


def test_geometry_helpers():
    rpy = np.array([[0.1, -0.2, 0.7], [0.0, 0.3, -1.2]])
    for k in range(2):
        expected = RollPitchYaw(rpy[k]).ToRotationMatrix().matrix()
        np.testing.assert_allclose(rotation_matrices(rpy)[k], expected, atol=1e-12)
    corners = sole_corners_in_world(sole_corners("right"), np.array([[1.0, 2.0, 0.0]]), np.zeros((1, 3)))
    np.testing.assert_allclose(corners[0, :, :2], sole_corners("right") + [1.0, 2.0])
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert distance_outside(np.array([0.5, 0.5]), square) == 0.0
    assert distance_outside(np.array([1.5, 0.5]), square) == pytest.approx(0.5)
    assert distance_outside(np.array([1.3, 1.4]), square) == pytest.approx(0.5)   # beyond a corner


def test_the_soles_are_the_log_s_own():
    """A ZMP 2 cm beyond the project model's left sole front edge is outside for a log of
    that model (no polygon keys, or its own), and inside for a log that names soles 1.5
    times as long: the check judges a log by the polygons it carries."""
    log = synthetic_log(state="LS")
    front = sole_corners("left")[:, 0].max()
    log["zmp"][:, 0] = front + 0.02
    limits = model_limits()
    assert check_log(log, limits=limits) == ["zmp_outside"]
    log["sole_polygon_l"], log["sole_polygon_r"] = sole_corners("left"), sole_corners("right")
    assert check_log(log, limits=limits) == ["zmp_outside"]
    log["sole_polygon_l"], log["sole_polygon_r"] = 1.5 * sole_corners("left"), 1.5 * sole_corners("right")
    assert check_log(log, limits=limits) == []


def test_joint_limits_and_names_are_the_robot_s():
    humanoid, jvrc1 = model_limits(), model_limits("jvrc1")
    assert len(humanoid.q_lower) == HUMANOID.num_joints and humanoid.joint_names == HUMANOID.joint_names
    assert len(jvrc1.q_lower) == JVRC1.num_joints and jvrc1.joint_names == JVRC1.joint_names
    assert np.all(jvrc1.q_lower < jvrc1.q_upper)


# ------------------------------------------------------------------ random_timeline

SEEDS = range(40)


def segments_of(timeline):
    return [e for e in timeline if "start" in e]


def test_each_robot_starts_from_its_own_scenarios(tmp_path):
    assert [start_scenario(s) for s in STARTS] == ["standing", "experiment1"]
    assert [start_scenario(s, "jvrc1") for s in STARTS] == ["jvrc1_standing", "jvrc1_experiment1"]
    timeline = random_timeline(3, start="experiment1", robot="jvrc1")
    path = tmp_path / "jvrc1.yaml"
    path.write_text(scenario_yaml("experiment1", timeline, duration=20.0, seed=3, robot="jvrc1"))
    scenario = load_scenario(str(path))
    assert scenario.robot == "jvrc1" and scenario.base == "jvrc1_experiment1"
    with pytest.raises(ValueError, match="robot 'hrp2'.*humanoid, jvrc1"):
        random_timeline(3, robot="hrp2")
    with pytest.raises(ValueError, match="start 'walking'.*standing, experiment1"):
        scenario_yaml("walking", [], duration=1.0)


def test_a_lift_lasts_as_long_as_the_robot_s_com_shift_takes(monkeypatch):
    """The generator times a lift by the distance between the sole centres: r_ref moves
    from the middle to the support sole centre at COM_SHIFT_SPEED per lever second, so
    with no extra lever time the lift's lever seconds differ between the two robots by
    half the difference of their centre distances over that speed (same seed, same draws)."""
    assert centre_distance(HUMANOID) == pytest.approx(2 * 0.095, abs=0.03)
    assert centre_distance(JVRC1) == pytest.approx(2 * 0.096, abs=0.03)
    monkeypatch.setattr(operator_fuzz, "LIFT_EXTRA", (0.0, 0.0))

    def lift_lever_seconds(robot):
        builder = operator_fuzz._Builder(np.random.default_rng(0), 20.0, "standing", shift_rate(robot))
        builder.lift(0.0)
        up = [s for s in builder.first if s["lever"][2] > 0]
        assert up and all(s["target"] == f"{builder.pred.free}_foot" for s in up)
        return sum(s["lever"][2] * (s["end"] - s["start"]) for s in up)

    expected = 0.5 * (centre_distance(JVRC1) - centre_distance(HUMANOID)) / operator_fuzz.COM_SHIFT_SPEED
    assert lift_lever_seconds(JVRC1) - lift_lever_seconds(HUMANOID) == pytest.approx(expected, abs=0.02)


def test_timeline_is_deterministic_per_seed():
    for start in STARTS:
        assert random_timeline(7, start=start) == random_timeline(7, start=start)
        assert random_timeline(7, start=start) != random_timeline(8, start=start)


@pytest.mark.parametrize("start", STARTS)
def test_timeline_respects_the_contract(tmp_path, start):
    for seed in SEEDS:
        timeline = random_timeline(seed, start=start, duration=20.0)
        path = tmp_path / f"{start}_seed{seed}.yaml"
        path.write_text(scenario_yaml(start, timeline, duration=20.0, seed=seed))
        scenario = load_scenario(str(path))                   # validates the timeline
        assert scenario.base == start and scenario.duration == 20.0
        assert len(scenario.operator) == len(timeline)
        segments = segments_of(timeline)
        for s in segments:
            assert MIN_SEGMENT - 1e-9 <= s["end"] - s["start"] <= MAX_SEGMENT + 1e-9
            assert 0.0 <= s["start"] and s["end"] <= 20.0
            assert all(-1.0 <= v <= 1.0 for v in s["lever"])
        for s in segments:                                    # at most two at once, never one target twice
            active = [o for o in segments if o["start"] <= s["start"] < o["end"]]
            assert len(active) <= 2, (seed, s)
            assert len({o["target"] for o in active}) == len(active), (seed, s)
        assert all(0.0 <= e["at"] < 20.0 for e in timeline if "event" in e)


def test_timelines_cover_targets_modes_and_lever_extremes():
    timelines = [random_timeline(seed, start=start) for seed in SEEDS for start in STARTS]
    segments = [s for tl in timelines for s in segments_of(tl)]
    assert {s["target"] for s in segments} == set(TARGETS)
    assert {(s["target"], s["mode"]) for s in segments} >= {(t, m) for t in TARGETS for m in ("translate", "rotate")}
    values = [v for s in segments for v in s["lever"]]
    assert {-1.0, 0.0, 1.0} <= set(values)
    assert min(values) == -1.0 and max(values) == 1.0
    assert sum("event" in e for tl in timelines for e in tl) >= 10
    gaps = sum(1 for tl in timelines for s in segments_of(tl)
               if not any(o["start"] <= s["start"] - 0.05 < o["end"] for o in segments_of(tl)))
    assert gaps > 0                                           # nobody at the joysticks at times


def _lift_then_down(timeline) -> bool:
    """A foot lifted, after the CoM reference was shifted by at least 4 lever seconds (the
    lift itself, or pressing the other foot down first: 2.8 s of full lever take r_ref from
    the middle to a sole centre, the rest raises the foot), later commanded down."""
    feet = [s for s in segments_of(timeline) if s["target"].endswith("_foot") and s["mode"] == "translate"]
    for foot, other in (("left_foot", "right_foot"), ("right_foot", "left_foot")):
        shifted = 0.0
        for s in feet:
            z, length = s["lever"][2], s["end"] - s["start"]
            if (s["target"] == foot and z > 0) or (s["target"] == other and z < 0):
                shifted += abs(z) * length
            elif s["target"] == foot and z < -0.3 and shifted >= 4.0:
                return True
    return False


def test_standing_timelines_are_biased_toward_a_lift_and_a_touchdown():
    share = np.mean([_lift_then_down(random_timeline(seed, start="standing")) for seed in SEEDS])
    assert share >= 0.6


def test_experiment1_timelines_start_with_the_free_right_foot():
    """In experiment1's LS the right foot is already free: its first commands move it or put
    it down (no lift), and the loaded left foot is not driven before the right one is down."""
    planned = 0
    for seed in SEEDS:
        feet = [s for s in segments_of(random_timeline(seed, start="experiment1")) if s["target"].endswith("_foot")]
        if not feet:
            continue
        planned += 1
        first_down = next(k for k, s in enumerate(feet)
                          if s["target"] == "right_foot" and s["mode"] == "translate" and s["lever"][2] < -0.3)
        assert all(s["target"] == "right_foot" for s in feet[:first_down + 1]), seed
        raised = sum(max(0.0, s["lever"][2]) * (s["end"] - s["start"])
                     for s in feet[:first_down] if s["mode"] == "translate")
        assert raised < 2.5, seed        # the free-foot moves: 12 cm up at most, never a lift
    assert planned >= 0.6 * len(SEEDS)


def test_short_timeline_ends_within_its_duration():
    for seed in SEEDS:
        timeline = random_timeline(seed, duration=6.0)
        assert all(e.get("end", e.get("at")) <= 6.0 for e in timeline)


# ------------------------------------------------------------------ closed loop

@pytest.mark.slow
@pytest.mark.parametrize("start, seed", [("standing", 0), ("standing", 1), ("experiment1", 0), ("experiment1", 1)])
def test_a_handful_of_campaign_timelines_run_clean(start, seed):
    """The first two seeds of each start of ``benchmarks/fuzz_operator.py``'s campaign, 20 s
    each: no fall, no flight, no loaded foot lifted, the ZMP inside the soles in contact, no
    NaN, no joint past its limit."""
    result = run_one(seed, start=start, duration=20.0)
    assert result.sim_time == pytest.approx(20.0, abs=0.01)
    assert result.causes == [], "\n".join(f"{f.cause} at {f.t:.2f} s: {f.detail}" for f in result.failures)


@pytest.mark.slow
@pytest.mark.parametrize("start, seed", [("standing", 0), ("experiment1", 0)])
def test_jvrc1_campaign_timelines_run_clean(start, seed):
    """The campaign on JVRC-1 (``--robot jvrc1``): the first seed of each start, 20 s,
    by the same checks with JVRC-1's soles (from its log) and joint limits."""
    result = run_one(seed, start=start, duration=20.0, robot="jvrc1")
    assert result.sim_time == pytest.approx(20.0, abs=0.01)
    assert result.causes == [], "\n".join(f"{f.cause} at {f.t:.2f} s: {f.detail}" for f in result.failures)
