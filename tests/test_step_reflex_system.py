"""Tests of systems/stepping/step_reflex_system.py: the step reflex beside a Stabilizer, every outside
input fixed (the standing reference of ``stabilizer_inputs``), without a plant."""
import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder, PortDataType

from stabilizer_inputs import (PERIOD, consistent_inputs, desired, fix_inputs, held_waist, measurement,
                               plant_sole_in_waist, sole_wrench)
from systems.stepping import capture_step
from systems.stepping.capture_step import IDLE, SWING, CaptureStepState, ReanchorRequest
from systems.humanoid_model import LEG_SLICES, NUM_JOINTS
from systems.balance.stabilizer import Stabilizer
from systems.balance.stabilizer_laws import SIDES, StabilizerGains, StabilizerState
from systems.stepping.step_config import CaptureStepConfig
from systems.stepping.step_reflex import StepPlan
from systems.stepping.step_reflex_system import StepReflexSystem


class Pair:
    """A Stabilizer and a StepReflexSystem wired as in the humanoid diagram; ``context()``
    fixes every outside input to ``values`` (``stabilizer_inputs.consistent_inputs``)."""

    def __init__(self, q0, gains=None, with_step=True):
        gains = gains or StabilizerGains()
        builder = DiagramBuilder()
        self.stabilizer = builder.AddSystem(Stabilizer(gains, q0, PERIOD))
        self.step = None
        if with_step:
            self.step = builder.AddSystem(StepReflexSystem(gains.step, PERIOD, contact_force=gains.contact_force))
        if with_step:
            s, r = self.stabilizer, self.step
            builder.Connect(s.get_reference_poses_output_port(), r.GetInputPort("reference_poses"))
            builder.Connect(s.get_stabilizer_state_output_port(), r.GetInputPort("stabilizer_state"))
            builder.Connect(s.get_zmp_reference_output_port(), r.GetInputPort("zmp_reference"))
            builder.Connect(s.get_modified_poses_output_port(), r.get_modified_poses_input_port())
            builder.Connect(r.get_step_plan_output_port(), s.get_step_plan_input_port())
            builder.Connect(r.get_step_command_output_port(), s.get_step_command_input_port())
        self.diagram = builder.Build()

    def context(self, values, reference):
        context = self.diagram.CreateDefaultContext()
        self.fix(context, values, reference)
        return context

    def fix(self, context, values, reference):
        fix_inputs(self.stabilizer, self.stabilizer.GetMyMutableContextFromRoot(context), values, reference)
        if self.step is not None:
            rc = self.step.GetMyMutableContextFromRoot(context)
            for name in ("zmp_ref", "support_feet"):
                self.step.GetInputPort(name).FixValue(rc, np.asarray(values[name], float))
            self.step.get_measurement_input_port().FixValue(rc, AbstractValue.Make(measurement(values, reference)))

    def tick(self, context, n=1):
        for _ in range(n):
            context.SetDiscreteState(self.diagram.EvalUniquePeriodicDiscreteUpdate(context))

    def q_cmd(self, context):
        return desired(self.stabilizer, self.stabilizer.GetMyContextFromRoot(context))[:NUM_JOINTS]

    def step_state(self, context) -> CaptureStepState:
        return CaptureStepState.from_vector(
            self.step.get_capture_step_state_output_port().Eval(self.step.GetMyContextFromRoot(context)))


def pushed_forward(q0, reference):
    """The CoM running forward at 0.8 m/s (capture point 22 cm ahead), the left foot the lighter."""
    values = consistent_inputs(q0, reference)
    values["com_velocity"] = np.array([0.8, 0.0, 0.0])
    values["wrench_l"] = sole_wrench(reference["X_WS"]["left"], reference["centres"]["left"], 100.0)
    values["wrench_r"] = sole_wrench(reference["X_WS"]["right"], reference["centres"]["right"],
                                     reference["weight"] - 100.0)
    return values


def test_ports():
    step = StepReflexSystem(CaptureStepConfig(), PERIOD)
    assert {step.get_input_port(i).get_name() for i in range(step.num_input_ports())} == {
        "reference_poses", "zmp_ref", "support_feet", "measurement", "stabilizer_state", "zmp_reference",
        "modified_poses"}
    for name in ("reference_poses", "measurement", "modified_poses"):
        assert step.GetInputPort(name).get_data_type() == PortDataType.kAbstractValued
    assert step.GetInputPort("stabilizer_state").size() == StabilizerState.SIZE
    assert step.get_capture_step_state_output_port().size() == CaptureStepState.SIZE
    assert step.get_reanchor_output_port().size() == ReanchorRequest.size_for(NUM_JOINTS + 7)
    for port in (step.get_step_plan_output_port(), step.get_step_command_output_port()):
        assert port.get_data_type() == PortDataType.kAbstractValued
    event = step.GetUniquePeriodicDiscreteUpdateAttribute()
    assert event.period_sec() == PERIOD and event.offset_sec() == 0.0


def test_a_bad_configuration_is_refused_with_the_field_named():
    with pytest.raises(ValueError, match=r"stabilizer\.step\.swing_time: 0\.0 is not allowed"):
        StepReflexSystem(CaptureStepConfig(swing_time=0.0), PERIOD)
    with pytest.raises(ValueError, match=r"contact_force: -1\.0 is not allowed; must be a positive number"):
        StepReflexSystem(CaptureStepConfig(), PERIOD, contact_force=-1.0)


def test_the_plan_does_not_depend_on_the_laws_poses():
    """The loop through the Stabilizer is not algebraic: the plan feeds through from the
    measurements only, the command from the laws' poses."""
    step = StepReflexSystem(CaptureStepConfig(), PERIOD)
    poses = step.get_modified_poses_input_port().get_index()
    plan, command = step.get_step_plan_output_port().get_index(), step.get_step_command_output_port().get_index()
    assert not step.HasDirectFeedthrough(poses, plan)
    assert step.HasDirectFeedthrough(poses, command)
    assert step.HasDirectFeedthrough(step.get_measurement_input_port().get_index(), plan)


def test_a_capture_point_outside_the_feet_starts_a_step_with_the_lighter_foot(q0, reference, plant):
    pair = Pair(q0)
    context = pair.context(consistent_inputs(q0, reference), reference)
    pair.tick(context, 3)
    assert pair.step_state(context).phase == IDLE
    pair.fix(context, pushed_forward(q0, reference), reference)
    pair.tick(context, 19)
    plan = pair.step.get_step_plan_output_port().Eval(pair.step.GetMyContextFromRoot(context))
    assert plan.state.phase == SWING and plan.support == {"left": False, "right": True}, \
        "the laws hold the stance foot alone"
    pair.tick(context)          # 0.1 s: the middle of the swing
    step_state = pair.step_state(context)
    assert step_state.phase == SWING and step_state.swing_side == "left"
    assert step_state.p_land[0] > 0.25
    q_cmd = pair.q_cmd(context)
    X_WB = held_waist(plant, q0, q_cmd, reference, "right")
    p_WS = {s: X_WB.multiply(plant_sole_in_waist(plant, q0, q_cmd, s)) for s in SIDES}
    # with the right sole held where it is, the waist has come down by the swing's planned
    # crouch and the left sole is up and on its way forward; the swing sole goes through the
    # measured waist, which these fixed inputs hold at the reference height, so it is
    # commanded that much lower than its target in W
    g = StabilizerGains().step
    crouch = capture_step.swing_crouch(step_state, g.swing_time, g.crouch, g.crouch_max_accel)
    assert 0.3 * g.crouch < crouch < 0.6 * g.crouch, "about half of it at mid-swing"
    assert X_WB.translation()[2] == pytest.approx(reference["X_WB"].translation()[2] - crouch, abs=3e-3)
    assert p_WS["left"][2] + crouch > 0.01
    assert p_WS["left"][0] > reference["X_WS"]["left"].translation()[0] + 0.05
    np.testing.assert_allclose(p_WS["right"], reference["X_WS"]["right"].translation(), atol=1e-6)


def test_without_the_step_reflex_the_stabilizer_keeps_both_feet_down(q0, reference, plant):
    """The paper's stabilizer alone: the same push moves no foot; both soles stay within
    the ankle laws' reach of their references."""
    pair = Pair(q0, with_step=False)
    context = pair.context(pushed_forward(q0, reference), reference)
    pair.tick(context, 20)
    q_cmd = pair.q_cmd(context)
    X_WB = held_waist(plant, q0, q_cmd, reference, "right")
    left = X_WB.multiply(plant_sole_in_waist(plant, q0, q_cmd, "left"))
    assert np.linalg.norm(left - reference["X_WS"]["left"].translation()) < 0.01


def test_the_plan_and_the_command_are_computed_once_per_tick(q0, reference):
    """Both halves are cached on this tick's inputs: evaluated again, the same objects."""
    pair = Pair(q0)
    context = pair.context(pushed_forward(q0, reference), reference)
    pair.tick(context, 2)
    rc = pair.step.GetMyContextFromRoot(context)
    plan = pair.step.get_step_plan_output_port().Eval(rc)
    assert isinstance(plan, StepPlan) and plan.state.phase == SWING
    assert pair.step.get_step_plan_output_port().Eval(rc) is plan
    command = pair.step.get_step_command_output_port().Eval(rc)
    assert pair.step.get_step_command_output_port().Eval(rc) is command
    assert command.state is not plan.state, "the command keeps its own copy of the state"


@pytest.mark.parametrize("feedforward", [False, True])
def test_the_swing_leg_gets_its_command_velocity_only_with_swing_feedforward(q0, reference, feedforward):
    """With ``swing_feedforward`` the swing leg's desired velocity is its command's rate over
    the tick (the stance leg and the rest keep v_ref, here zero); without it every joint
    gets v_ref and the plant's PD pulls the swing leg toward rest."""
    pair = Pair(q0, StabilizerGains(step=CaptureStepConfig(swing_feedforward=feedforward)))
    context = pair.context(pushed_forward(q0, reference), reference)
    pair.tick(context, 15)
    previous = pair.q_cmd(context).copy()
    pair.tick(context)
    step_state = pair.step_state(context)
    assert step_state.phase == SWING and step_state.swing_side == "left"
    command = desired(pair.stabilizer, pair.stabilizer.GetMyContextFromRoot(context))
    q_cmd, v_cmd = command[:NUM_JOINTS], command[NUM_JOINTS:]
    left = LEG_SLICES["left"]
    rate = (q_cmd[left] - previous[left]) / PERIOD
    assert np.abs(rate).max() > 0.5             # rad/s: the swing leg moves
    if feedforward:
        np.testing.assert_allclose(v_cmd[left], rate, atol=1e-9)
    else:
        np.testing.assert_array_equal(v_cmd[left], 0.0)
    np.testing.assert_array_equal(np.delete(v_cmd, np.arange(NUM_JOINTS)[left]), 0.0)
