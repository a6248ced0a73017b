"""The paper's Experiment 2 (Fig. 9) in closed loop: stepping with foot operation autonomy."""
import numpy as np
import pytest

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.scenario import load_scenario
from systems.humanoid_model import sole_center
from systems.zmp import distance_inside_polygon, sole_polygon_in_world
from systems.capture_step import CaptureStepState

pytestmark = pytest.mark.slow   # every test reads the module's 32 s closed-loop runs

THRESHOLD = 50.0


@pytest.fixture(scope="module", params=["full", "paper"])
def log(request):
    """The experiment's log with every system (``full``) and with the paper's method alone."""
    scenario = load_scenario("experiment2")
    scenario.method = request.param
    assert scenario.supervisor.initial_state == "LBS"
    assert scenario.supervisor.force_threshold == THRESHOLD
    result = simulate(MakeHumanoidDiagram(scenario))
    assert not result.fell, result.fall_reason
    return result.log


def transitions(log):
    s = log["support_state"]
    idx = np.nonzero(s[1:] != s[:-1])[0] + 1
    return [(float(log["t"][i]), s[i - 1], s[i], i) for i in idx]


def test_staggered_stance_right_foot_ahead_and_to_the_right(log):
    assert log["p_r_sole"][0, 0] - log["p_l_sole"][0, 0] > 0.05
    assert log["p_r_sole"][0, 1] < log["p_l_sole"][0, 1] - 0.19
    assert log["support_state"][0] == "LBS"


def test_the_push_feedback_never_acts_in_the_teleoperation(log):
    # the capture point trails the moving reference by at most 3.6 cm, under stabilizer.dcm.push_on
    assert not np.any(log["dcm_feedback"] == 2)


def test_the_paper_sequence_of_states(log):
    seq = [(a, b) for _, a, b, _ in transitions(log)]
    assert seq == [("LBS", "LS"), ("LS", "LBS"), ("LBS", "CS")]


def test_r_ref_moves_toward_the_pressed_foot_then_back(log):
    t, r_ref = log["t"], log["r_ref"]
    c_r = log["p_r_sole"][0, :2] + sole_center("right")
    c_l = log["p_l_sole"][0, :2] + sole_center("left")
    d_r = np.linalg.norm(r_ref[:, :2] - c_r, axis=1)
    d_l = np.linalg.norm(r_ref[:, :2] - c_l, axis=1)
    i0, i8, i12, i16 = (np.searchsorted(t, x) for x in (0.1, 8.4, 12.0, 15.9))
    assert d_r[i8] < d_r[i0] - 0.15          # 0-8.5 s: toward the right foot
    moving = d_r[i0:i8] > 0.005              # until it reaches the right sole centre
    assert np.all(np.diff(d_r[i0:i8])[moving[:-1]] <= 1e-9)
    assert d_l[i16] < d_l[i12] - 0.15        # 12-16 s: back to the left sole
    # never jumped: at most com_shift_speed * dt per tick (0.10 m/s * 5 ms)
    assert np.max(np.linalg.norm(np.diff(r_ref, axis=0), axis=1)) <= 0.10 * 0.005 + 1e-6


def test_lift_waits_then_lbs_to_ls_at_16_s(log):
    t_ls = next(t for t, a, b, _ in transitions(log) if (a, b) == ("LBS", "LS"))
    assert abs(t_ls - 16.0) <= 1.5
    before = log["t"] < t_ls
    # a loaded foot never lifts: the right sole stays on the ground until the transition
    assert np.max(log["p_r_sole"][before, 2]) < 0.002
    waits = set(log["supervisor_reason"][(log["t"] > 12.0) & before])
    assert any(r.startswith("lift waits") for r in waits)


def test_right_foot_lifts_at_least_3_cm_in_ls(log):
    ls = log["support_state"] == "LS"
    assert np.max(log["p_r_sole"][ls, 2]) >= 0.03
    assert np.all(log["fz_r"][ls][20:] < THRESHOLD)  # really free once it has lifted off


def test_zmp_inside_left_sole_polygon_from_the_transition_on(log):
    ls = np.nonzero(log["support_state"] == "LS")[0]
    for i in ls:
        poly = sole_polygon_in_world("left", log["p_l_sole"][i], log["rpy_l_sole"][i, 2])
        assert distance_inside_polygon(log["zmp"][i], poly) > 0.0, log["t"][i]


def test_touchdown_past_the_force_threshold_then_return_to_cs(log, request):
    (t5, _, _, i5), = [(t, a, b, i) for t, a, b, i in transitions(log) if (a, b) == ("LS", "LBS")]
    assert log["fz_r"][i5] >= THRESHOLD               # the tick the supervisor saw it
    ls = log["support_state"] == "LS"
    assert np.all(log["fz_r"][ls] < THRESHOLD)        # never past it while still in LS
    assert log["operator_twists"][i5, 4 * 6 + 5] < 0.0  # while commanded down
    after = log["t"] > t5
    if request.node.callspec.params["log"] == "full":
        assert np.min(log["fz_r"][after]) > 5.0       # and the foot stays down from then on
    else:
        # without the landing-speed limit the foot, put down at the operator's speed,
        # bounces off the stiff ground once after Transition 5, then stays down
        assert np.min(log["fz_r"][after]) < 5.0
        assert np.min(log["fz_r"][log["t"] > t5 + 1.0]) > 5.0
    (t10, *_), = [x for x in transitions(log) if (x[1], x[2]) == ("LBS", "CS")]
    assert 27.0 <= t10 <= 27.1
    assert log["t"][-1] >= 31.9


def test_support_foot_never_moved(log):
    # the left sole is a support sole throughout (LBS, LS, CS): it neither lifts nor slides
    assert np.max(np.abs(log["p_l_sole"] - log["p_l_sole"][0])) < 0.002
    assert np.min(log["fz_l"]) > 10.0


def test_no_capture_step_in_the_operators_step(log):
    # the operator's slow step never throws the capture point out of the polygon
    assert np.all(log["capture_step_state"][:, CaptureStepState.column("phase")] == 0)


def test_without_the_force_distribution_the_loaded_foot_never_lifts():
    """Double support on stiff position-controlled legs is statically indeterminate: with
    the CoM over the left sole the right sole still carries load, and only the stabilizer's
    foot force difference control takes it off. Without it, the supervisor never lifts."""
    scenario = load_scenario("experiment2")
    scenario.duration = 19.0
    scenario.stabilizer.enabled = False
    result = simulate(MakeHumanoidDiagram(scenario))
    log = result.log
    assert not result.fell
    assert "LS" not in set(log["support_state"])
    late = log["t"] > 17.0
    assert np.all(log["fz_r"][late] >= THRESHOLD)
    assert set(log["supervisor_reason"][late]) == {"lift waits: right foot still loaded"}
    assert np.max(log["p_r_sole"][:, 2]) < 0.002
