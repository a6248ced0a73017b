"""The paper's Experiment 2 (Fig. 9) in closed loop: stepping with foot operation autonomy."""
import numpy as np
import pytest

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.scenario import load_scenario
from systems.zmp import distance_inside_polygon
from systems.stepping.capture_step import CaptureStepState

pytestmark = pytest.mark.slow   # every test reads the module's 32 s closed-loop runs

THRESHOLD = 50.0
#: the experiment on each robot: the project model's and JVRC-1's (the same operator timeline)
SCENARIOS = ["experiment2", "jvrc1_experiment2"]
RUNS = [(scenario, method) for scenario in SCENARIOS for method in ("full", "paper")]


@pytest.fixture(scope="module", params=RUNS, ids=[f"{s}-{m}" for s, m in RUNS])
def log(request):
    """The experiment's log on each robot with every system (``full``) and with the paper's method alone."""
    name, method = request.param
    scenario = load_scenario(name)
    scenario.method = method
    assert scenario.supervisor.initial_state == "LBS"
    assert scenario.supervisor.force_threshold == THRESHOLD
    assert scenario.operator == load_scenario("experiment2").operator   # the paper's timeline
    result = simulate(MakeHumanoidDiagram(scenario))
    assert not result.fell, result.fall_reason
    return result.log


#: Where JVRC-1 misses a criterion of the paper (measured on jvrc1_experiment2, the
#: criteria unchanged): (test, run id) -> what was measured and why.
JVRC1_KNOWN = {
    ("test_lift_waits_then_lbs_to_ls_at_16_s", "jvrc1_experiment2-full"):
        "right sole up 2.47 mm (< 2 mm required) at t = 0.65 s, loaded, in LBS: the stance starts with "
        "289/287 N on the soles but the CoM over the left one, the body rolls left (ZMP y 0.134 m, 4 mm "
        "inside the left sole's outer edge) and the right sole rolls 20 mrad (paper method: 1.16 mm)",
    ("test_touchdown_past_the_force_threshold_then_return_to_cs", "jvrc1_experiment2-full"):
        "fz_r 55.6 N >= 50 N in LS at t = 16.445 s, 35 ms after LBS -> LS (16.41 s; 'free foot held: it "
        "met something'), and after T5 (24.105 s) the sole, landing rolled, bounces off: fz_r 0 N "
        "at 24.28 s (> 5 N required)",
    ("test_support_foot_never_moved", "jvrc1_experiment2-full"):
        "left sole moved 3.84 mm (< 2 mm required), fz_l 0 N (> 10 N) from 4.51 to 5.895 s: pressing the "
        "right foot, the CoM overshoots the right sole centre by 22 mm (y -0.1335 m at 5 s, centre "
        "-0.111 m), the left sole unloads, tilts up 2.4 mm and lands 3 mm outward (y 0.0961 -> 0.0991 m)",
    ("test_r_ref_moves_toward_the_pressed_foot_then_back", "jvrc1_experiment2-paper"):
        "r_ref moves up to 0.647 mm per 5 ms tick (0.129 m/s > com_shift_speed 0.10 m/s) at 27.835 s, "
        "in CS after T10 (27.01 s)",
    ("test_touchdown_past_the_force_threshold_then_return_to_cs", "jvrc1_experiment2-paper"):
        "fz_r 52.0 N >= 50 N in LS at t = 16.45 s, 10 ms after LBS -> LS (16.44 s)",
    ("test_support_foot_never_moved", "jvrc1_experiment2-paper"):
        "left sole moved 35.1 mm (< 2 mm required), fz_l 0 N (> 10 N) at times between 4.505 and 28.095 s: "
        "the CoM overshoots the right sole centre in the press (as with full) and the sole slides outward "
        "after T10",
    ("test_without_the_force_distribution_the_loaded_foot_never_lifts", "jvrc1_experiment2"):
        "without the stabilizer JVRC-1's right sole does unload: fz_r < 50 N at 16.455 s, "
        "LBS -> LS, and it lifts 59.8 mm (the project model's right sole keeps >= 50 N)",
}


def known_jvrc1_miss(request):
    """Marks this test xfail (strict) where :data:`JVRC1_KNOWN` records JVRC-1 missing it."""
    key = (request.node.originalname, request.node.callspec.id)
    if key in JVRC1_KNOWN:
        request.applymarker(pytest.mark.xfail(strict=True, reason=JVRC1_KNOWN[key]))


def sole_polygon(log, side, i):
    """Corners (N x 2, m, W) of ``side``'s sole polygon at sample ``i``: the log's own
    polygon (``sole_polygon_l``/``_r``, in the sole frame) at the logged sole pose."""
    s = side[0]
    yaw = log[f"rpy_{s}_sole"][i, 2]
    c, sn = np.cos(yaw), np.sin(yaw)
    return log[f"sole_polygon_{s}"] @ np.array([[c, -sn], [sn, c]]).T + log[f"p_{s}_sole"][i, :2]


def sole_centre(log, side, i):
    return sole_polygon(log, side, i).mean(axis=0)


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


def test_r_ref_moves_toward_the_pressed_foot_then_back(log, request):
    known_jvrc1_miss(request)
    t, r_ref = log["t"], log["r_ref"]
    c_r = sole_centre(log, "right", 0)
    c_l = sole_centre(log, "left", 0)
    d_r = np.linalg.norm(r_ref[:, :2] - c_r, axis=1)
    d_l = np.linalg.norm(r_ref[:, :2] - c_l, axis=1)
    i0, i8, i12, i16 = (np.searchsorted(t, x) for x in (0.1, 8.4, 12.0, 15.9))
    assert d_r[i8] < d_r[i0] - 0.15          # 0-8.5 s: toward the right foot
    moving = d_r[i0:i8] > 0.005              # until it reaches the right sole centre
    assert np.all(np.diff(d_r[i0:i8])[moving[:-1]] <= 1e-9)
    assert d_l[i16] < d_l[i12] - 0.15        # 12-16 s: back to the left sole
    # never jumped: at most com_shift_speed * dt per tick (0.10 m/s * 5 ms)
    assert np.max(np.linalg.norm(np.diff(r_ref, axis=0), axis=1)) <= 0.10 * 0.005 + 1e-6


def test_lift_waits_then_lbs_to_ls_at_16_s(log, request):
    known_jvrc1_miss(request)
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
        assert distance_inside_polygon(log["zmp"][i], sole_polygon(log, "left", i)) > 0.0, log["t"][i]


def test_touchdown_past_the_force_threshold_then_return_to_cs(log, request):
    known_jvrc1_miss(request)
    (t5, _, _, i5), = [(t, a, b, i) for t, a, b, i in transitions(log) if (a, b) == ("LS", "LBS")]
    assert log["fz_r"][i5] >= THRESHOLD               # the tick the supervisor saw it
    ls = log["support_state"] == "LS"
    assert np.all(log["fz_r"][ls] < THRESHOLD)        # never past it while still in LS
    assert log["operator_twists"][i5, 4 * 6 + 5] < 0.0  # while commanded down
    after = log["t"] > t5
    if request.node.callspec.params["log"][1] == "full":
        assert np.min(log["fz_r"][after]) > 5.0       # and the foot stays down from then on
    else:
        # without the landing-speed limit the foot, put down at the operator's speed,
        # bounces off the stiff ground once after Transition 5, then stays down
        assert np.min(log["fz_r"][after]) < 5.0
        assert np.min(log["fz_r"][log["t"] > t5 + 1.0]) > 5.0
    (t10, *_), = [x for x in transitions(log) if (x[1], x[2]) == ("LBS", "CS")]
    assert 27.0 <= t10 <= 27.1
    assert log["t"][-1] >= 31.9


def test_support_foot_never_moved(log, request):
    known_jvrc1_miss(request)
    # the left sole is a support sole throughout (LBS, LS, CS): it neither lifts nor slides
    assert np.max(np.abs(log["p_l_sole"] - log["p_l_sole"][0])) < 0.002
    assert np.min(log["fz_l"]) > 10.0


def test_no_capture_step_in_the_operators_step(log, request):
    # the operator's slow step never throws the capture point out of the polygon; the
    # paper's method has no step reflex at all
    if request.node.callspec.id.endswith("-paper"):
        assert "capture_step_state" not in log
    else:
        assert np.all(log["capture_step_state"][:, CaptureStepState.column("phase")] == 0)


@pytest.mark.parametrize("name", SCENARIOS)
def test_without_the_force_distribution_the_loaded_foot_never_lifts(name, request):
    """Double support on stiff position-controlled legs is statically indeterminate: with
    the CoM over the left sole the right sole still carries load, and only the stabilizer's
    foot force difference control takes it off. Without it, the supervisor never lifts."""
    known_jvrc1_miss(request)
    scenario = load_scenario(name)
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
