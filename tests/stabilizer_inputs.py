"""What the Stabilizer's unit tests feed it: the standing scenario's reference with
consistent inputs (half the weight at each sole centre, the ZMP at their midpoint, a level
IMU), and the helpers that tick a system on fixed inputs and read its command back."""
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw

from diagrams.humanoid_diagram import initial_positions
from diagrams.scenario import load_scenario
from systems.sensing.foot_sensors import Measurement
from systems.humanoid_model import NUM_JOINTS, SOLE_FRAMES, sole_center
from systems.balance.stabilizer_laws import SIDES

PERIOD = 0.005


def standing_q0(plant):
    return initial_positions(plant, load_scenario("standing"))


def standing_reference(plant, q0):
    """Sole poses, sole centres (W) and the waist pose of q0, and the weight."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    X_WS = {s: plant.GetFrameByName(SOLE_FRAMES[s]).CalcPoseInWorld(context) for s in SIDES}
    centres = {s: X_WS[s].multiply(np.r_[sole_center(s), 0.0]) for s in SIDES}
    X_WB = plant.GetBodyByName("waist").EvalPoseInWorld(context)
    return dict(X_WS=X_WS, centres=centres, X_WB=X_WB, weight=plant.CalcTotalMass(context) * 9.81,
                p_WCom=plant.CalcCenterOfMassPositionInWorld(context))


def sole_wrench(X_WS, cop_W, f):
    """[torque; force] (W axes) about the sole origin of a vertical force f at the W point cop_W."""
    force = np.array([0.0, 0.0, f])
    return np.r_[np.cross(cop_W - X_WS.translation(), force), force]


def consistent_inputs(q0, ref, v_ref=None, shift=np.zeros(2)):
    """Every port's value: the reference, half the weight at each sole's centre (+ shift), level IMU."""
    cop = {s: ref["centres"][s] + np.r_[shift, 0.0] for s in SIDES}
    zmp = 0.5 * (cop["left"][:2] + cop["right"][:2])
    return {
        "q_ref": q0[7:].copy(), "v_ref": np.zeros(NUM_JOINTS) if v_ref is None else v_ref,
        "base_pose_ref": q0[:7].copy(),
        "waist_rpy_ref": RollPitchYaw(ref["X_WB"].rotation()).vector(),
        "zmp_ref": 0.5 * (ref["centres"]["left"][:2] + ref["centres"]["right"][:2]),
        "support_feet": np.array([1.0, 1.0]),
        "wrench_l": sole_wrench(ref["X_WS"]["left"], cop["left"], ref["weight"] / 2),
        "wrench_r": sole_wrench(ref["X_WS"]["right"], cop["right"], ref["weight"] / 2),
        "zmp": zmp, "waist_rpy": RollPitchYaw(ref["X_WB"].rotation()).vector(),
        "waist_angular_velocity": np.zeros(3),
        "p_waist": ref["X_WB"].translation(), "com": ref["p_WCom"], "com_velocity": np.zeros(3),
    }


#: the keys of ``consistent_inputs`` that the ``measurement`` port carries
SENSOR_KEYS = Measurement.PORT_NAMES


def fix_inputs(system, context, values, ref=None):
    """Fixes ``system``'s input ports to ``values``; the sensor keys go into its
    ``measurement`` port as one ``Measurement`` (:func:`measurement`)."""
    for name, value in values.items():
        if name not in SENSOR_KEYS:
            system.GetInputPort(name).FixValue(context, np.asarray(value, float))
    system.GetInputPort("measurement").FixValue(context, AbstractValue.Make(measurement(values, ref)))


def fixed_context(system, values, ref=None):
    context = system.CreateDefaultContext()
    fix_inputs(system, context, values, ref)
    return context


def tick(system, context, n=1):
    for _ in range(n):
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def desired(system, context):
    return system.get_desired_state_output_port().Eval(context)


def held_waist(plant, q0, q_cmd, ref, side):
    """The waist pose of the commanded joints when ``side``'s sole is held at its reference pose."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.r_[q0[:7], q_cmd])
    X_WB = plant.GetBodyByName("waist").EvalPoseInWorld(context)
    X_WS = plant.GetFrameByName(SOLE_FRAMES[side]).CalcPoseInWorld(context)
    return ref["X_WS"][side].multiply(X_WS.inverse().multiply(X_WB))


def measurement(values, ref=None) -> Measurement:
    """The FootSensors ``measurement`` of the ``consistent_inputs`` ``values``, the soles
    level at their reference poses in ``ref`` (at the origin without it)."""
    if ref is None:
        return Measurement.from_port_values(values)
    return Measurement.from_port_values(values, p_sole={s: ref["X_WS"][s].translation().copy() for s in SIDES},
                                        rpy_sole={s: RollPitchYaw(ref["X_WS"][s].rotation()).vector() for s in SIDES})


def plant_sole_in_waist(plant, q0, q_cmd, side):
    """``side``'s sole origin in the waist frame for the commanded joints."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.r_[q0[:7], q_cmd])
    X_WB = plant.GetBodyByName("waist").EvalPoseInWorld(context)
    return X_WB.inverse().multiply(plant.GetFrameByName(SOLE_FRAMES[side]).CalcPoseInWorld(context).translation())
