"""The Measurement record of systems/sensing/foot_sensors.py: its port-name view and back, and the logged vector."""
import numpy as np

from systems.sensing.foot_sensors import Measurement


def test_port_values_and_back_and_the_sole_poses():
    rng = np.random.default_rng(3)
    m = Measurement(wrench={"left": rng.normal(size=6), "right": rng.normal(size=6)}, zmp=rng.normal(size=2),
                    com=rng.normal(size=3), com_velocity=rng.normal(size=3),
                    p_sole={"left": rng.normal(size=3), "right": rng.normal(size=3)},
                    rpy_sole={"left": rng.normal(size=3), "right": rng.normal(size=3)},
                    p_waist=rng.normal(size=3), rpy_waist=rng.normal(size=3), w_waist=rng.normal(size=3))
    values = m.port_values()
    assert tuple(values) == Measurement.PORT_NAMES
    assert values["waist_rpy"] is m.rpy_waist and values["wrench_r"] is m.wrench["right"], "no copies"
    back = Measurement.from_port_values(values, p_sole=m.p_sole, rpy_sole=m.rpy_sole)
    for name in ("zmp", "com", "com_velocity", "p_waist", "rpy_waist", "w_waist"):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name))
    for side in ("left", "right"):
        np.testing.assert_array_equal(back.wrench[side], m.wrench[side])
    poses = m.sole_poses()
    np.testing.assert_array_equal(poses.position("right"), m.p_sole["right"])
    assert poses.yaw("left") == m.rpy_sole["left"][2]
    at_origin = Measurement.from_port_values(values)
    np.testing.assert_array_equal(at_origin.p_sole["left"], 0.0)


def test_measured_signals_port_is_the_vector_ports_end_to_end():
    """The ``measured_signals`` port (what the logger records) carries each named vector
    port's value at its slice, in a standing robot's diagram with real contact."""
    from diagrams.humanoid_diagram import MakeHumanoidDiagram
    from diagrams.scenario import load_scenario
    from pydrake.systems.analysis import Simulator

    station = MakeHumanoidDiagram(load_scenario("standing"))
    simulator = Simulator(station.diagram)
    simulator.AdvanceTo(0.2)
    context = station.sensors.GetMyContextFromRoot(simulator.get_context())
    signals = station.sensors.GetOutputPort("measured_signals").Eval(context)
    slices = Measurement.signal_slices()
    assert list(slices) == ["zmp", "com", "wrench_l", "wrench_r", "p_l_sole", "p_r_sole", "p_waist", "rpy_l_sole",
                            "rpy_r_sole", "rpy_waist", "waist_angular_velocity"]
    assert len(signals) == slices["waist_angular_velocity"].stop == 38
    for name, rows in slices.items():
        np.testing.assert_array_equal(signals[rows], station.sensors.GetOutputPort(name).Eval(context), err_msg=name)
    assert signals[slices["wrench_l"]][5] > 100.0, "the left sole carries the robot"
