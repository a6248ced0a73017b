"""The step reflex's commands (systems/stepping/step_reflex.py), without a diagram."""
import numpy as np
import pytest

from models.robot_description import HUMANOID
from systems.stepping import capture_step as cs
from systems.stepping.capture_step import LANDED, SWING, CaptureStepState
from systems.humanoid_model import LEG_SLICES, NUM_JOINTS, joint_position_limits, make_reference_plant
from systems.balance.leg_ik import hip_point
from systems.sole_poses import SolePoses
from systems.balance.stabilizer_laws import StabilizerGains
from systems.stepping.step_config import CaptureStepConfig
from systems.stepping.step_reflex import StepInputs, StepPlan, StepReflex

DT = 0.005


def reflex_parts():
    """(plant, context, lower, upper, period) of a StepReflex on the project's model."""
    plant = make_reference_plant()
    lower, upper = joint_position_limits(plant)
    return plant, plant.CreateDefaultContext(), lower, upper, DT


@pytest.fixture(scope="module")
def reflex():
    return StepReflex(StabilizerGains(), *reflex_parts())


def _soles():
    p = {"left": np.array([0.0, 0.095, 0.0]), "right": np.array([0.0, -0.095, 0.0])}
    return p, {"left": np.eye(3), "right": np.eye(3)}


def _inputs(fz=(300.0, 0.0)):
    p_WS, R_WS = _soles()
    return StepInputs(
        zmp_ref=np.zeros(2), support={"left": True, "right": False},
        wrench={"left": np.r_[0, 0, 0, 0, 0, fz[0]], "right": np.r_[0, 0, 0, 0, 0, fz[1]]},
        R_WS=R_WS, p_WS=p_WS)


def _measured(p_waist=(0.0, 0.0, 0.70), sole_z=(0.0, 0.0), fz=(300.0, 0.0)):
    return {"waist_rpy": np.zeros(3), "p_waist": np.array(p_waist),
            "sole_poses": SolePoses(left_position=np.array([0.0, 0.095, sole_z[0]]),
                                    right_position=np.array([0.0, -0.095, sole_z[1]])),
            "wrench_l": np.r_[0, 0, 0, 0, 0, fz[0]], "wrench_r": np.r_[0, 0, 0, 0, 0, fz[1]]}


def _swing(t, p_land=(0.30, -0.12, 0.0), double=0):
    return CaptureStepState(phase=SWING, side=1, t=t, p_start=np.array([0.0, -0.095, 0.0]),
                            p_land=np.array(p_land), p_stance=np.array([0.0, 0.095, 0.0]), double=double)


WEIGHT = 58.0 * 9.81  # N, about the project's model's (the test below reads the reflex's own)


def _planned(state, duration, g=StabilizerGains()):
    """The planned crouch (m) of the default step at ``state.t`` of a ``duration`` s swing."""
    return cs.swing_crouch(state, duration, g.step.crouch, g.step.crouch_max_accel)


def test_the_swing_crouches_the_waist_and_keeps_the_swing_ankle_within_the_legs_reach(reflex):
    g = StabilizerGains()
    p_B, R_B = np.array([0.0, 0.0, 0.70]), np.eye(3)
    p_WS, R_WS = _soles()
    for t in (0.05, 0.1, 0.2):
        state = _swing(t, p_land=(0.60, -0.12, 0.0))  # beyond the leg's reach
        # on its plan last tick, the stance sole carrying the robot: the planned crouch
        state.crouch_swing = _planned(_swing(t - DT), g.step.swing_time)
        soles = {s: (p_WS[s].copy(), R_WS[s].copy()) for s in p_WS}
        p_cmd, soles = reflex.swing_command(state, _measured(), _inputs(fz=(600.0, 0.0)), p_B, R_B, soles)
        assert p_B[2] - p_cmd[2] == pytest.approx(_planned(state, g.step.swing_time))
        assert state.crouch_swing == pytest.approx(p_B[2] - p_cmd[2]), "kept for the next tick"
        p_ankle = soles["right"][0] + np.array([0.0, 0.0, HUMANOID.leg.ankle_height])
        # commanded through the measured waist: it is the commanded one lowered by the crouch
        reach = np.linalg.norm(p_ankle - hip_point("right", p_cmd, R_B))
        assert reach <= g.step.reach * (HUMANOID.leg.thigh + HUMANOID.leg.shank) + 1e-9
        np.testing.assert_array_equal(soles["left"][0], p_WS["left"]), "the stance sole is left to the laws"


def test_the_crouch_waits_while_the_stance_sole_is_unloaded_and_catches_up_no_faster_than_planned(reflex):
    """The waist comes down only while the stance sole carries the robot: with it unloaded
    the crouch holds; loaded again it closes the gap to its plan at the plan's peak speed,
    never in a jump."""
    g = StabilizerGains()
    p_B, R_B = np.array([0.0, 0.0, 0.70]), np.eye(3)
    p_WS, R_WS = _soles()
    weight = reflex._weight
    assert weight == pytest.approx(WEIGHT, rel=0.2)
    peak_step = cs.crouch_peak_speed(g.step.crouch, g.step.swing_time, g.step.crouch_max_accel) * DT
    state = _swing(0.1)
    state.crouch_swing = 0.005
    planned = _planned(state, g.step.swing_time)
    unloaded = _inputs(fz=((g.step.crouch_load - 0.05) * weight, 0.0))
    p_cmd, _ = reflex.swing_command(state, _measured(), unloaded, p_B, R_B, {s: (p_WS[s], R_WS[s]) for s in p_WS})
    assert state.crouch_swing == pytest.approx(0.005) and p_B[2] - p_cmd[2] == pytest.approx(0.005)
    half = _inputs(fz=((g.step.crouch_load + 0.5 * g.step.crouch_load_span) * weight, 0.0))
    reflex.swing_command(state, _measured(), half, p_B, R_B, {s: (p_WS[s], R_WS[s]) for s in p_WS})
    assert state.crouch_swing == pytest.approx(0.005 + 0.5 * peak_step), "half the rate, capped at the peak"
    loaded = _inputs(fz=(weight, 0.0))
    for _ in range(200):
        before = state.crouch_swing
        reflex.swing_command(state, _measured(), loaded, p_B, R_B, {s: (p_WS[s], R_WS[s]) for s in p_WS})
        assert 0.0 <= state.crouch_swing - before <= peak_step + 1e-12
    assert state.crouch_swing == pytest.approx(planned), "caught up with its plan"
    off = StepReflex(StabilizerGains(step=CaptureStepConfig(crouch_load=0.0)), *reflex_parts())
    state = _swing(0.1)
    state.crouch_swing = _planned(_swing(0.1 - DT), g.step.swing_time)
    off.swing_command(state, _measured(), _inputs(fz=(0.0, 0.0)), p_B, R_B, {s: (p_WS[s], R_WS[s]) for s in p_WS})
    assert state.crouch_swing == pytest.approx(planned), "crouch_load 0: the plan whatever the load"
    for kind in ("double", "crossover"):    # not held back: the lift gate loaded it; a crossover
        state = _swing(0.1)
        setattr(state, kind, 1)
        duration = cs.swing_duration(g, bool(state.crossover))
        before = _swing(0.1 - DT)
        state.crouch_swing = _planned(before, duration)
        reflex.swing_command(state, _measured(), unloaded, p_B, R_B, {s: (p_WS[s], R_WS[s]) for s in p_WS})
        assert state.crouch_swing == pytest.approx(_planned(state, duration)), kind
        assert state.crouch_swing > _planned(before, duration), kind


def test_the_stance_sole_is_pressed_onto_its_ground_while_the_swing_waits_to_lift(reflex):
    g = StabilizerGains(step=CaptureStepConfig(lift_gate=True))
    gated = StepReflex(g, *reflex_parts())
    assert not cs.waiting_to_lift(_swing(0.0), g), "from single support the stance carries the robot"
    state = _swing(0.0, double=1)
    assert cs.waiting_to_lift(state, g)
    p_WS, R_WS = _soles()
    soles = {s: (p_WS[s].copy(), R_WS[s].copy()) for s in p_WS}
    p_B = np.array([0.0, 0.0, 0.70])
    _, soles = gated.swing_command(state, _measured(), _inputs(), p_B, np.eye(3), soles)
    assert soles["left"][0][2] == pytest.approx(-g.step.press)
    np.testing.assert_array_equal(soles["right"][0], p_WS["right"])


def test_a_lifted_unloaded_sole_is_lowered_and_a_follow_up_swing_is_not(reflex):
    g = StabilizerGains()
    p_WS, R_WS = _soles()
    correction = (np.eye(3), np.zeros(3))
    for follow, lowered_sides in ((0, {"left", "right"}), (1, {"right"})):
        state = CaptureStepState(phase=LANDED, side=1, t=0.5, follow=follow, ground=np.zeros(2),
                                 p_land=np.array([0.3, -0.12, 0.0]), p_stance=np.array([0.0, 0.095, 0.0]))
        previous = CaptureStepState(**{k: getattr(state, k) for k in ("phase", "side", "t", "follow", "ground")})
        soles = {s: (p_WS[s].copy(), R_WS[s].copy()) for s in p_WS}
        out = state
        lowered = reflex.lower_lifted_soles(previous, out, _measured(sole_z=(0.02, 0.02), fz=(0.0, 0.0)),
                                            correction, soles)
        for s in ("left", "right"):
            drop = p_WS[s][2] - lowered[s][0][2]
            if s in lowered_sides:
                k = cs.SIDE_INDEX[s]
                expected = cs.smooth_reach(0.0, cs.reach_down(state, s, 0.02, 0.0, g.contact_force,
                                                              g.step.reach_down), DT, g.step.reach_time)
                assert drop == pytest.approx(expected) and drop > 0.0
                assert state.reach[k] == pytest.approx(drop)
            else:
                assert drop == 0.0, "the follow-up step's swing sole is on its own path"


def test_without_a_landed_map_nothing_is_lowered_and_the_lowering_is_reset(reflex):
    state = _swing(0.1)
    state.reach = np.array([0.01, 0.01])
    p_WS, R_WS = _soles()
    soles = {s: (p_WS[s], R_WS[s]) for s in p_WS}
    assert reflex.lower_lifted_soles(_swing(0.095), state, _measured(), None, soles) is soles
    np.testing.assert_array_equal(state.reach, 0.0)


def _command(reflex, state, previous=None):
    """The reflex's command for ``state`` (a plan with the reference soles, no landed map)."""
    p_WS, R_WS = _soles()
    plan = StepPlan(previous=previous or state, state=state)
    soles = {s: (p_WS[s].copy(), R_WS[s].copy()) for s in p_WS}
    return reflex.command(plan, _inputs(), _measured(), None, np.array([0.0, 0.0, 0.70]), np.eye(3), soles)


def test_the_landing_leg_yields_from_its_first_contact_for_as_long_as_configured(reflex):
    g = StabilizerGains()
    before_contact = CaptureStepState(phase=LANDED, side=1, t=0.01, contact_t=-1.0)
    assert _command(reflex, before_contact).yield_fraction == 0.0
    landing = CaptureStepState(phase=LANDED, side=1, t=0.02, contact_t=0.0)
    command = _command(reflex, landing)
    assert command.yield_side == "right"
    assert command.yield_fraction == cs.landing_yield(landing, g.step.landing_yield, g.step.landing_yield_time) > 0.0
    late = CaptureStepState(phase=LANDED, side=1, t=0.2, contact_t=2 * g.step.landing_yield_time)
    assert _command(reflex, late).yield_fraction == 0.0


def test_the_swing_leg_alone_gets_its_commands_velocity(reflex):
    assert _command(reflex, _swing(0.1), previous=_swing(0.095)).feedforward_side == "right"
    assert _command(reflex, CaptureStepState()).feedforward_side is None
    no_feedforward = StepReflex(StabilizerGains(step=CaptureStepConfig(swing_feedforward=False)),
                                *reflex_parts())
    assert _command(no_feedforward, _swing(0.1), previous=_swing(0.095)).feedforward_side is None


def _at_rest_over(side_y=0.095, fz=(300.0, 0.0)):
    u = _measured(fz=fz)
    u.update(com=np.array([0.0, side_y, 0.75]), com_velocity=np.zeros(3))
    return u


def test_an_idle_plan_leaves_the_laws_inputs_alone(reflex):
    """At rest over the left sole nothing steps: no support feet, soles or ZMP reference
    of the step's own for the laws."""
    plan = reflex.plan(CaptureStepState(), _inputs(), _at_rest_over(), np.zeros(2), np.eye(3), np.zeros(37),
                       np.zeros(2))
    assert plan.state.phase == cs.IDLE
    assert plan.support is None and plan.p_WS is None and plan.correction is None and plan.zmp_ref is None
    assert not plan.hold_zmp


def test_a_swinging_plan_takes_the_swing_foot_out_of_the_laws_support(reflex):
    previous = _swing(0.05)
    inputs = _inputs()
    inputs.support = {"left": True, "right": True}      # the supervisor's, before the step
    plan = reflex.plan(previous, inputs, _at_rest_over(), np.zeros(2), np.eye(3), np.zeros(37), np.zeros(2))
    assert plan.state.phase == SWING and plan.state.t == pytest.approx(0.055)
    assert plan.previous is previous
    assert plan.support == {"left": True, "right": False}
    assert plan.correction is None and plan.zmp_ref is None, "no landed map before touchdown"
