"""The humanoid diagram: plant, sensors, controllers and the logger, built from a Scenario.

``MakeHumanoidDiagram(scenario, meshcat=None)`` returns a :class:`HumanoidStation`
with the diagram and the handles a script needs; ``simulate(station, ...)`` runs it
and returns the log. Both follow Tedrake's *manipulation* repository's shape. The robot
is the scenario's (``robot``, a name of ``models.robot_description.ROBOTS``); every
system is built with its description (``station.robot``).
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box, ProximityProperties, SceneGraph
from pydrake.geometry import AddContactMaterial
from pydrake.math import RigidTransform, RotationMatrix, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, MatrixGain, Multiplexer, VectorLogSink

from diagrams.scenario import Scenario, effective_scenario, resolved_stance
from systems.balance_overlay import BalanceOverlay
from systems.disturbance_forces import DisturbanceForces
from systems.supervision.foot_state_machine import REASON_TEXT, SupervisorReason, SupportState
from systems.supervision.command_governor import CommandGovernor
from systems.supervision.foot_state_supervisor import FootStateSupervisor
from systems.operator.input_device import InputDevice
from systems.operator.joystick import TimelineSource
from systems.operator.meshcat_joystick import MeshcatJoystickSource
from systems.motion.rmc_motion_generator import RmcMotionGenerator
from systems.balance.stabilizer import Stabilizer
from systems.stepping.step_reflex_system import StepReflexSystem
from systems.sensing.foot_sensors import FootSensors, Measurement
from models.robot_description import HUMANOID, RobotDescription, robot_description
from systems.humanoid_model import add_humanoid
from systems.motion.rmc import unsupported_structure
from systems.stance import com_target, sole_pose, solve_stance
from systems.zmp import sole_polygon_in_world

CONTROL_PERIOD = 0.005  # s, every controller's tick and the log's sample period
GROUND_STIFFNESS = 1.0e6  # N/m, point-contact stiffness of the ground (the soles' is the same)
GROUND_DISSIPATION = 10.0  # s/m, Hunt-Crossley dissipation of the ground (the soles' is the same)


def initial_sole_penetration(plant: MultibodyPlant, robot: RobotDescription = HUMANOID) -> float:
    """How far (m) the soles start into the ground: the static deflection of the sole
    contacts (a sphere at each corner of each of ``robot``'s sole polygons, series stiffness k/2 each)
    under the robot's weight (the plant's gravity), so that the first samples already
    carry about the weight and the ZMP is defined from t = 0. The mass is the plant's
    (default context), rounded to the milligram: the start does not depend on the order
    in which the links' masses add up."""
    mass = round(plant.CalcTotalMass(plant.CreateDefaultContext()), 6)
    gravity = -float(plant.gravity_field().gravity_vector()[2])
    contacts = sum(len(robot.sole_corners(side)) for side in ("left", "right"))
    return mass * gravity / (contacts * GROUND_STIFFNESS / 2)


@dataclass
class HumanoidStation:
    """A built diagram and the handles scripts and tests use."""
    scenario: Scenario
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    instance: object
    sensors: FootSensors
    q0: np.ndarray                       # initial generalized positions
    logger: VectorLogSink = None         #: one logger of every logged signal, multiplexed
    log_columns: dict[str, slice] = field(default_factory=dict)  #: log key -> its rows in ``logger``'s data
    systems: dict[str, object] = field(default_factory=dict)
    meshcat: object = None
    robot: RobotDescription = HUMANOID   #: the humanoid the plant holds and the controllers are built for

    def plant_context(self, root_context):
        return self.plant.GetMyContextFromRoot(root_context)


def ground_rotation(tilt_deg) -> RotationMatrix:
    """R_WG of the ground for ``ground_tilt_deg`` = [roll, pitch] (deg); pitch > 0 rises toward +x."""
    return RotationMatrix(RollPitchYaw(np.radians(tilt_deg[0]), -np.radians(tilt_deg[1]), 0.0))


def _add_ground(plant: MultibodyPlant, tilt_deg) -> None:
    props = ProximityProperties()
    AddContactMaterial(dissipation=GROUND_DISSIPATION, point_stiffness=GROUND_STIFFNESS, friction=CoulombFriction(1.0, 1.0),
                       properties=props)
    # A thick box rather than a HalfSpace: same point contact, and no warning from
    # the deformable-contact pipeline, which does not support rigid half spaces.
    R_WG = ground_rotation(tilt_deg)
    X_WG = RigidTransform(R_WG, R_WG.multiply([0.0, 0.0, -0.5]))
    plant.RegisterCollisionGeometry(plant.world_body(), X_WG, Box(20.0, 20.0, 1.0), "ground", props)
    plant.RegisterVisualGeometry(plant.world_body(), X_WG, Box(20.0, 20.0, 1.0),
                                 "ground_visual", np.array([0.55, 0.6, 0.55, 1.0]))


def _set_pd_gains(plant: MultibodyPlant, scenario: Scenario, robot: RobotDescription) -> None:
    group_of = {j: g for g, joints in robot.joint_groups.items() for j in joints}
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        g = scenario.pd_gains[group_of[actuator.joint().name()]]
        actuator.set_controller_gains(PdControllerGains(p=g.kp, d=g.kd))


def apply_model_error(station: "HumanoidStation", plant_context) -> None:
    """Scales the plant's link masses in ``plant_context`` by (1 + scenario.mass_error).

    Only the simulated plant changes; the RMC generator and the stabilizer keep the
    nominal reference model, so this is a model error as a real robot has one.
    """
    scenario, plant = station.scenario, station.plant
    if scenario.mass_error == 0.0:
        return
    names = scenario.mass_error_bodies
    for index in plant.GetBodyIndices(station.instance):
        body = plant.get_body(index)
        if not names or body.name() in names:
            body.SetMass(plant_context, body.default_mass() * (1.0 + scenario.mass_error))


def initial_positions(plant: MultibodyPlant, scenario: Scenario, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The scenario's initial stance of ``robot`` (in ``plant``) as full generalized positions;
    the joints other than the legs' are ``stance.joints``, or the robot's half-sitting; an
    unset foot or waist height is ``robot``'s (``diagrams.scenario.resolved_stance``)."""
    st = resolved_stance(scenario.stance, robot)
    # On tilted ground the soles start level, lifted so that their highest corner on the
    # slope just touches it (the stabilizer's foot adjustment then lays them flat).
    lift = {}
    for side, foot, extra in (("left", st.left_foot, st.left_foot_lift), ("right", st.right_foot, st.right_foot_lift)):
        corners = sole_polygon_in_world(side, np.r_[foot[:2], 0.0], foot[2], robot)
        lift[side] = extra + max(ground_height_at(scenario.ground_tilt_deg, c) for c in corners)
    penetration = initial_sole_penetration(plant, robot)
    X_WSl = sole_pose(st.left_foot, lift["left"] - penetration)
    X_WSr = sole_pose(st.right_foot, lift["right"] - penetration)
    context = plant.CreateDefaultContext()
    yaw = 0.5 * (st.left_foot[2] + st.right_foot[2])
    return solve_stance(plant, context, X_WSl=X_WSl, X_WSr=X_WSr,
                        com_target_xy=com_target(st.com_over, X_WSl, X_WSr, robot),
                        waist_height=st.waist_height + min(lift.values()), waist_yaw=yaw,
                        other_joints=stance_joints(st, robot), robot=robot)


def stance_joints(stance, robot: RobotDescription) -> dict[str, float]:
    """The initial joints other than the legs' (rad, by name): ``stance.joints``, or when
    that is unset (None) ``robot``'s half-sitting without its legs."""
    if stance.joints is not None:
        return stance.joints
    legs = set(robot.joint_groups["legs"])
    return {k: v for k, v in robot.half_sitting.items() if k not in legs}


def disturbances_of(scenario: Scenario, robot: RobotDescription) -> list:
    """The scenario's disturbances, those with no ``body`` ("") on ``robot``'s floating base."""
    return [d if d.body else dataclasses.replace(d, body=robot.base_body) for d in scenario.disturbances]


def unsupported(robot: RobotDescription, scenario: Scenario) -> str:
    """Why the diagram cannot run ``robot`` with ``scenario`` yet ("" if it can)."""
    reasons = []
    why = unsupported_structure(robot)
    if why:
        reasons.append(why)
    if scenario.governor.enabled and robot.body_box is None:
        reasons.append(f"{robot.name}: the command governor needs the description's body_box")
    return "; ".join(reasons)


def ground_height_at(tilt_deg, p_xy) -> float:
    """Height (m) of the (tilted) ground plane through the origin at the point ``p_xy``."""
    n = ground_rotation(tilt_deg).matrix()[:, 2]
    return float(-(n[0] * p_xy[0] + n[1] * p_xy[1]) / n[2])


def _add_step_reflex(builder, scenario: Scenario, robot, rmc, static_zmp, supervisor, sensors, stabilizer):
    """The capture step (``StepReflexSystem``) beside the stabilizer: it reads the same
    references and measurements, plans before the laws and commands on their poses; after
    a step it hands the new stance to the generator and the supervisor."""
    step_reflex = builder.AddSystem(StepReflexSystem(scenario.stabilizer.step, period=CONTROL_PERIOD,
                                                     contact_force=scenario.stabilizer.contact_force, robot=robot))
    step_reflex.set_name("step_reflex")
    builder.Connect(stabilizer.get_reference_poses_output_port(), step_reflex.GetInputPort("reference_poses"))
    builder.Connect(static_zmp.get_output_port(), step_reflex.GetInputPort("zmp_ref"))
    builder.Connect(supervisor.get_support_feet_output_port(), step_reflex.GetInputPort("support_feet"))
    builder.Connect(sensors.GetOutputPort("measurement"), step_reflex.get_measurement_input_port())
    builder.Connect(stabilizer.get_stabilizer_state_output_port(), step_reflex.GetInputPort("stabilizer_state"))
    builder.Connect(stabilizer.get_zmp_reference_output_port(), step_reflex.GetInputPort("zmp_reference"))
    builder.Connect(stabilizer.get_modified_poses_output_port(), step_reflex.get_modified_poses_input_port())
    builder.Connect(step_reflex.get_step_plan_output_port(), stabilizer.get_step_plan_input_port())
    builder.Connect(step_reflex.get_step_command_output_port(), stabilizer.get_step_command_input_port())
    builder.Connect(step_reflex.get_reanchor_output_port(), rmc.get_reanchor_input_port())
    builder.Connect(step_reflex.get_reanchor_output_port(), supervisor.get_reanchor_input_port())
    builder.Connect(step_reflex.get_capture_step_state_output_port(), supervisor.get_capture_step_state_input_port())
    return step_reflex


def MakeHumanoidDiagram(scenario: Scenario, meshcat=None, *, live: bool = False,
                        operator_source=None) -> HumanoidStation:
    """Builds the humanoid diagram for ``scenario``; visualizes in ``meshcat`` if given.

    The operator is the scenario's timeline, unless ``live`` (needs ``meshcat``): the
    Meshcat keyboard/gamepad, or ``operator_source``: any object with the joystick-source
    interface ``read(t, t_prev) -> SourceReading``, e.g. ``LcmJoystickSource``.
    """
    scenario = effective_scenario(scenario)
    robot = robot_description(scenario.robot)
    why = unsupported(robot, scenario)
    if why:
        raise ValueError(f"robot: {scenario.robot!r} cannot run the diagram yet ({why}); "
                         f"the robot that runs it: {HUMANOID.name}")
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    plant.set_name("plant")
    instance = add_humanoid(plant, robot=robot)
    _add_ground(plant, scenario.ground_tilt_deg)
    _set_pd_gains(plant, scenario, robot)
    plant.Finalize()
    for name in scenario.mass_error_bodies:
        if not plant.HasBodyNamed(name):
            raise ValueError(f"mass_error_bodies: no link named {name!r}")
    q0 = initial_positions(plant, scenario, robot)
    plant.SetDefaultPositions(q0)

    sensors = builder.AddSystem(FootSensors(plant, robot=robot))
    sensors.set_name("sensors")
    builder.Connect(plant.get_state_output_port(), sensors.get_state_input_port())
    builder.Connect(plant.get_contact_results_output_port(), sensors.get_contact_results_input_port())

    pushes = builder.AddSystem(DisturbanceForces(plant, disturbances_of(scenario, robot)))
    pushes.set_name("disturbances")
    builder.Connect(pushes.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())

    station = HumanoidStation(scenario=scenario, diagram=None, plant=plant, scene_graph=scene_graph,
                              instance=instance, sensors=sensors, q0=q0, meshcat=meshcat, robot=robot)
    n = robot.num_joints
    state = plant.get_state_output_port(instance)
    log_ranges = {"q_joints": (state, 7, n), "v_joints": (state, plant.num_positions(instance) + 6, n)}
    joint_positions = _select(builder, state, 7, n, "joint_positions")
    signals = sensors.GetOutputPort("measured_signals")
    log_ranges.update({name: (signals, rows.start, rows.stop - rows.start)
                       for name, rows in Measurement.signal_slices().items()})
    log_ranges.update(_add_controllers(builder, station, live=live, operator_source=operator_source,
                                       joint_positions=joint_positions))
    station.logger, station.log_columns = _add_logger(builder, log_ranges)

    if meshcat is not None:
        # MeshcatVisualizer alone: AddDefaultVisualization would also publish LCM
        # (multicast) for drake_visualizer, which this project never does.
        from pydrake.geometry import MeshcatVisualizer
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
        overlay = builder.AddSystem(BalanceOverlay(meshcat, edge_margin=scenario.supervisor.zmp_margin, robot=robot))
        overlay.set_name("balance_overlay")
        supervisor = station.systems["supervisor"]
        builder.Connect(sensors.GetOutputPort("zmp"), overlay.get_zmp_input_port())
        builder.Connect(sensors.GetOutputPort("com"), overlay.get_com_input_port())
        builder.Connect(sensors.GetOutputPort("com_velocity"), overlay.get_com_velocity_input_port())
        builder.Connect(sensors.GetOutputPort("sole_poses"), overlay.get_sole_poses_input_port())
        builder.Connect(supervisor.get_r_ref_output_port(), overlay.get_r_ref_input_port())
        builder.Connect(supervisor.get_support_feet_output_port(), overlay.get_support_feet_input_port())
        station.systems["balance_overlay"] = overlay

    station.diagram = builder.Build()
    station.diagram.set_name("humanoid_teleop")
    return station


def _add_controllers(builder: DiagramBuilder, station: HumanoidStation, *, live: bool,
                     operator_source=None, joint_positions=None) -> dict:
    """The control chain: InputDevice -> FootStateSupervisor -> RMC generator -> plant PD actuators.
    ``joint_positions``: the plant's measured joint positions (the stabilizer's landing yield).

    Returns what else to log, by log key: (output port, first entry, size).
    """
    scenario, plant, sensors, robot = station.scenario, station.plant, station.sensors, station.robot
    n = robot.num_joints
    dev = scenario.input_device
    if live and operator_source is not None:
        raise ValueError("operator: choose one source, live Meshcat or operator_source")
    if operator_source is not None:
        source = operator_source
    elif live:
        if station.meshcat is None:
            raise ValueError("live operation needs a Meshcat instance (--meshcat)")
        source = MeshcatJoystickSource(station.meshcat)
    else:
        source = TimelineSource(scenario.operator)
    device = builder.AddSystem(InputDevice(source, max_linear_speed=dev.max_linear_speed,
                                           max_angular_speed=dev.max_angular_speed,
                                           filter_cutoff=dev.filter_cutoff, period=CONTROL_PERIOD))
    device.set_name("input_device")

    com0 = _com_of(plant, station.q0)
    supervisor = builder.AddSystem(FootStateSupervisor(
        scenario.supervisor, r_ref_initial=com0, period_sec=CONTROL_PERIOD,
        governor=_governor(scenario, plant, station.q0, robot), max_linear_speed=dev.max_linear_speed,
        robot=robot))
    supervisor.set_name("foot_state_supervisor")
    builder.Connect(device.get_target_twists_output_port(), supervisor.get_operator_twists_input_port())
    builder.Connect(device.get_return_to_cs_output_port(), supervisor.get_return_to_cs_input_port())
    builder.Connect(sensors.GetOutputPort("foot_normal_forces"), supervisor.get_foot_normal_forces_input_port())
    builder.Connect(sensors.GetOutputPort("zmp"), supervisor.get_zmp_input_port())
    builder.Connect(sensors.GetOutputPort("sole_poses"), supervisor.get_sole_poses_input_port())

    rmc = builder.AddSystem(RmcMotionGenerator(scenario.rmc, station.q0, period=CONTROL_PERIOD, robot=robot))
    rmc.set_name("rmc_motion_generator")
    builder.Connect(supervisor.get_gated_twists_output_port(), rmc.GetInputPort("target_twists"))
    builder.Connect(supervisor.get_r_ref_output_port(), rmc.GetInputPort("r_ref"))
    builder.Connect(supervisor.get_support_feet_output_port(), rmc.GetInputPort("support_feet"))
    builder.Connect(rmc.GetOutputPort("reference_kinematics"), supervisor.get_reference_kinematics_input_port())
    builder.Connect(rmc.GetOutputPort("twist_scale"), supervisor.get_twist_scale_input_port())
    builder.Connect(rmc.GetOutputPort("momentum_at_limit"), supervisor.get_momentum_at_limit_input_port())
    extra_logs = {}
    if scenario.stabilizer.enabled:
        stabilizer = builder.AddSystem(Stabilizer(scenario.stabilizer, station.q0, period=CONTROL_PERIOD,
                                                  robot=robot))
        stabilizer.set_name("stabilizer")
        for name in ("q_ref", "v_ref", "base_pose_ref", "waist_rpy_ref"):
            builder.Connect(rmc.GetOutputPort(name), stabilizer.GetInputPort(name))
        # The stabilizer's ZMP reference is the static one, the reference CoM's ground
        # projection: with S = [Px Py Pz Lz] the generator leaves Lx, Ly free, so its
        # momentum-rate ZMP misses their share and would bias the ZMP control.
        static_zmp = builder.AddSystem(MatrixGain(np.eye(2, 3)))
        static_zmp.set_name("static_zmp_ref")
        builder.Connect(rmc.GetOutputPort("com_ref"), static_zmp.get_input_port())
        builder.Connect(static_zmp.get_output_port(), stabilizer.GetInputPort("zmp_ref"))
        builder.Connect(supervisor.get_support_feet_output_port(), stabilizer.GetInputPort("support_feet"))
        builder.Connect(sensors.GetOutputPort("measurement"), stabilizer.GetInputPort("measurement"))
        builder.Connect(stabilizer.get_desired_state_output_port(),
                        plant.get_desired_state_input_port(station.instance))
        if joint_positions is not None:
            builder.Connect(joint_positions, stabilizer.GetInputPort("joint_positions"))
        extra_logs["q_cmd"] = (stabilizer.get_desired_state_output_port(), 0, n)
        if scenario.stabilizer.step.enabled:
            step_reflex = _add_step_reflex(builder, scenario, robot, rmc, static_zmp, supervisor, sensors, stabilizer)
            station.systems["step_reflex"] = step_reflex
            extra_logs["capture_step_state"] = step_reflex.get_capture_step_state_output_port()
        station.systems["stabilizer"] = stabilizer
        extra_logs["stabilizer_state"] = stabilizer.get_stabilizer_state_output_port()
        extra_logs["stabilizer_zmp_ref"] = stabilizer.get_zmp_reference_output_port()
        extra_logs["dcm_feedback"] = stabilizer.get_dcm_feedback_output_port()
    else:
        builder.Connect(rmc.GetOutputPort("desired_state"), plant.get_desired_state_input_port(station.instance))
        extra_logs["q_cmd"] = (rmc.GetOutputPort("desired_state"), 0, n)

    station.systems.update(input_device=device, supervisor=supervisor, rmc=rmc)
    logged = extra_logs | {
        "com_ref": rmc.GetOutputPort("com_ref"),
        "zmp_ref": rmc.GetOutputPort("zmp_ref"),
        "momentum_ref": rmc.GetOutputPort("momentum_ref"),
        "rpy_waist_ref": rmc.GetOutputPort("waist_rpy_ref"),
        "q_ref": rmc.GetOutputPort("q_ref"),
        "sole_poses_ref": rmc.GetOutputPort("sole_poses_ref"),
        "r_ref": supervisor.get_r_ref_output_port(),
        "support_state_code": supervisor.get_support_state_output_port(),
        "supervisor_reason_code": supervisor.get_reason_output_port(),
        "balance_factor": supervisor.get_balance_factor_output_port(),
        "twist_scale": rmc.GetOutputPort("twist_scale"),
        "operator_twists": device.get_target_twists_output_port(),
        "lever_raw": device.get_lever_raw_output_port(),
        "bad_input_count": device.get_bad_input_count_output_port(),
    }
    return {name: entry if isinstance(entry, tuple) else (entry, 0, entry.size()) for name, entry in logged.items()}


def _add_logger(builder: DiagramBuilder, ranges: dict) -> tuple[VectorLogSink, dict[str, slice]]:
    """One logger, sampled every control period, of every logged signal: ``ranges`` maps
    a log key to (output port, first entry, size). Each port enters a Multiplexer once;
    returns the logger and each key's rows in its data."""
    inputs: dict[tuple, int] = {}   # (system id, port index) -> first row of that port
    ports = []
    rows = 0
    columns = {}
    for key, (port, start, size) in ranges.items():
        which = (id(port.get_system()), int(port.get_index()))
        if which not in inputs:
            inputs[which] = rows
            ports.append(port)
            rows += port.size()
        columns[key] = slice(inputs[which] + start, inputs[which] + start + size)
    mux = builder.AddSystem(Multiplexer([port.size() for port in ports]))
    mux.set_name("logged_signals")
    for i, port in enumerate(ports):
        builder.Connect(port, mux.get_input_port(i))
    logger = LogVectorOutput(mux.get_output_port(0), builder, publish_period=CONTROL_PERIOD)
    logger.set_name("log")
    return logger, columns


def _select(builder, port, start: int, size: int, name: str):
    """An output port carrying ``port``'s entries [start, start + size) (for a logger)."""
    selector = builder.AddSystem(MatrixGain(np.eye(port.size())[start:start + size]))
    selector.set_name(f"select_{name}")
    builder.Connect(port, selector.get_input_port())
    return selector.get_output_port()


def _governor(scenario: Scenario, plant: MultibodyPlant, q0: np.ndarray,
              robot: RobotDescription) -> CommandGovernor | None:
    """The command governor of the scenario (None when ``governor.enabled`` is false); the
    shoulders' positions (each arm's first joint) in the waist frame are read from the
    plant at ``q0`` (the chest joints, which carry the shoulders, are held by the RMC)."""
    if not scenario.governor.enabled:
        return None
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    waist = plant.GetBodyByName(robot.base_body).body_frame()
    shoulders = {side: plant.GetJointByName(robot.limbs[f"{side}_arm"][0]).frame_on_parent()
                 .CalcPose(context, waist).translation() for side in ("right", "left")}
    return CommandGovernor(scenario.governor, shoulders_B=shoulders,
                           sole_corners={side: robot.sole_corners(side) for side in ("left", "right")},
                           dt=CONTROL_PERIOD, body_box=robot.body_box)


def _com_of(plant: MultibodyPlant, q: np.ndarray) -> np.ndarray:
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.CalcCenterOfMassPositionInWorld(context)


# ---------------------------------------------------------------- running

@dataclass
class SimulationResult:
    """What ``simulate`` returns: the log, and whether (and why) the robot fell."""
    log: dict[str, np.ndarray]
    fell: bool
    fall_reason: str
    wall_time: float
    interrupted: bool = False

    @property
    def realtime_factor(self) -> float:
        return float(self.log["t"][-1]) / max(self.wall_time, 1e-9) if len(self.log["t"]) else 0.0


def fall_check(station: HumanoidStation, plant_context) -> str:
    """'' if the robot stands, else why it is considered fallen (scenario ``fall``)."""
    crit = station.scenario.fall
    x = station.plant.GetPositionsAndVelocities(plant_context)
    if not np.all(np.isfinite(x)):
        return "NaN in the plant state"
    X_WB = station.plant.GetBodyByName(station.robot.base_body).EvalPoseInWorld(plant_context)
    if X_WB.translation()[2] < crit.min_waist_height:
        return f"waist height {X_WB.translation()[2]:.3f} m below {crit.min_waist_height} m"
    tilt = math.degrees(math.acos(np.clip(X_WB.rotation().matrix()[2, 2], -1.0, 1.0)))
    if tilt > crit.max_tilt_deg:
        return f"waist tilted {tilt:.1f} deg, beyond {crit.max_tilt_deg} deg"
    return ""


def supervisor_status(station: HumanoidStation, root_context) -> str:
    """The support state and the supervisor's reason, e.g. "LBS  lift waits: ...", for a live display."""
    supervisor = station.systems["supervisor"]
    context = supervisor.GetMyContextFromRoot(root_context)
    state = SupportState(int(supervisor.get_support_state_output_port().Eval(context)[0])).name
    reason = REASON_TEXT[SupervisorReason(int(supervisor.get_reason_output_port().Eval(context)[0]))]
    return f"{state}  {reason}".rstrip()


def collect_log(station: HumanoidStation, root_context) -> dict[str, np.ndarray]:
    """The logger's contents as named arrays (N rows, time first); see README for keys."""
    data = station.logger.FindLog(root_context)
    # The t = 0 sample precedes the plant's first step: its contact results are still
    # empty (no foot force, no ZMP). The log starts at the first step, t = 5 ms.
    keep = data.sample_times() > 0.0
    samples = data.data()[:, keep]
    log: dict[str, np.ndarray] = {"t": data.sample_times()[keep].copy()}
    for name, rows in station.log_columns.items():
        log[name] = samples[rows].T.copy()
    log["fz_l"] = log["wrench_l"][:, 5].copy()
    log["fz_r"] = log["wrench_r"][:, 5].copy()
    codes = log.pop("support_state_code")[:, 0].astype(int)
    log["support_state"] = np.array([SupportState(c).name for c in codes])
    reasons = log.pop("supervisor_reason_code")[:, 0].astype(int)
    log["supervisor_reason"] = np.array([REASON_TEXT[SupervisorReason(c)] for c in reasons])
    log["bad_input_count"] = log["bad_input_count"][:, 0]
    if "dcm_feedback" in log:
        log["dcm_feedback"] = log["dcm_feedback"][:, 0].astype(int)
    log.update(robot_keys(station, root_context))
    return log


def robot_keys(station: HumanoidStation, root_context) -> dict[str, np.ndarray]:
    """The log keys that name the robot, so that a log can be judged without its model:
    ``robot`` (its name), ``mass`` (kg, the plant's), ``sole_polygon_l``/``sole_polygon_r``
    (each sole's corners in its sole frame, (N, 2) m, counter-clockwise)."""
    plant = station.plant
    mass = plant.CalcTotalMass(station.plant_context(root_context), [station.instance])
    return {"robot": np.array(station.robot.name), "mass": np.array(float(mass)),
            "sole_polygon_l": station.robot.sole_corners("left"),
            "sole_polygon_r": station.robot.sole_corners("right")}


def simulate(station: HumanoidStation, *, duration: float | None = None, progress: bool = False,
             stop_on_fall: bool = True, realtime_rate: float = 0.0) -> SimulationResult:
    """Runs the station's diagram for ``duration`` s (default: the scenario's).

    Checks the fall criteria every 0.1 s of simulated time and stops at a fall when
    ``stop_on_fall``. With ``progress``, prints the simulated time and real-time
    factor to stderr about once a second of wall time.
    """
    duration = station.scenario.duration if duration is None else duration
    simulator = Simulator(station.diagram)
    simulator.set_target_realtime_rate(realtime_rate)
    root = simulator.get_mutable_context()
    plant_context = station.plant_context(root)
    apply_model_error(station, plant_context)
    simulator.Initialize()
    start = time.perf_counter()
    last_print = start
    fall_reason = ""
    interrupted = False
    t = 0.0
    step = 0.1
    while t < duration - 1e-9:
        t = min(duration, t + step)
        try:
            simulator.AdvanceTo(t)
        except KeyboardInterrupt:  # Ctrl-C: keep what was simulated
            interrupted = True
            break
        fall_reason = fall_check(station, plant_context)
        if fall_reason and stop_on_fall:
            break
        now = time.perf_counter()
        if progress and now - last_print > 1.0:
            last_print = now
            print(f"\r  t = {t:6.2f} / {duration:.2f} s  ({t / (now - start):.2f}x real time)  "
                  f"{supervisor_status(station, root):<60s}", end="", file=sys.stderr, flush=True)
    wall = time.perf_counter() - start
    if progress:
        print(f"\r  t = {t:6.2f} / {duration:.2f} s  done in {wall:.1f} s ({t / wall:.2f}x real time)",
              file=sys.stderr, flush=True)
    return SimulationResult(log=collect_log(station, root), fell=bool(fall_reason),
                            fall_reason=fall_reason, wall_time=wall, interrupted=interrupted)


def save_log(log: dict[str, np.ndarray], path: str) -> None:
    """Writes the log as an ``.npz`` of named arrays (see README, "Log keys")."""
    np.savez_compressed(path, **log)


def load_log(path: str) -> dict[str, np.ndarray]:
    """Reads a log written by :func:`save_log`."""
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}
