import textwrap
from pathlib import Path

import pytest

from diagrams.scenario import ScenarioError, effective_scenario, load_scenario, paper_method, shipped_scenarios

HERE = Path(__file__).parent / "scenarios"


def write(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent(text))
    return str(path)


def test_standing_is_shipped_with_the_defaults():
    assert "standing" in shipped_scenarios()
    s = load_scenario("standing")
    assert s.duration == 10.0 and s.plant.time_step == 0.005 and s.operator == []
    assert s.rmc.k == 10.0 and s.rmc.selection == ["Px", "Py", "Pz", "Lz"]


def test_base_then_override_merges_field_by_field(tmp_path):
    s = load_scenario(write(tmp_path, """
        base: standing
        duration: 2.5
        pd_gains: {legs: {kp: 123.0, kd: 4.0}, chest: {kp: 1.0, kd: 0.0}, neck: {kp: 1.0, kd: 0.0},
                   arms: {kp: 1.0, kd: 0.0}, hands: {kp: 1.0, kd: 0.0}}
        supervisor: {force_threshold: 60.0}
        """))
    assert s.duration == 2.5 and s.base == "standing"
    assert s.pd_gains["legs"].kp == 123.0
    assert s.supervisor.force_threshold == 60.0 and s.supervisor.zmp_margin == 0.01


def test_misspelt_field_names_the_field_and_the_allowed_ones():
    with pytest.raises(ScenarioError, match=r"unknown field 'duraton'.*allowed: .*duration"):
        load_scenario(str(HERE / "misspelt_field.yaml"))


def test_negative_duration_names_the_field():
    with pytest.raises(ScenarioError, match=r"^duration: -1.0 is not allowed"):
        load_scenario(str(HERE / "negative_duration.yaml"))


@pytest.mark.parametrize("text, field", [
    ("duration: fast", "duration: expected a number"),
    ("disturbances: [{start: 0.0, end: 1.0, body: waist}]", "disturbances[0]: missing field 'force'"),
    ("disturbances: [{start: 1.0, end: 0.5, body: waist, force: [1, 0, 0]}]", "disturbances[0].start/end"),
    ("plant: {discrete_contact_approximation: tamsi}",
     "plant.discrete_contact_approximation: 'tamsi' is not allowed; must be one of lagged"),
    ("plant: {time_step: 0.01}", "plant.time_step: 0.01 is not allowed; must be in (0, 0.005] s"),
    ("plant: {time_stp: 0.001}", "plant: unknown field 'time_stp'; allowed: time_step"),
    ("plant: {contact_model: soft}", "plant.contact_model: 'soft' is not allowed; must be one of point"),
    ("rmc: {selection: [Px, Qz]}", "rmc.selection"),
    ("stance: {joints: {l_knee: 0.3}}", "stance.joints.l_knee"),
    ("operator: [{start: 0.0, end: 1.0, target: rigth_foot, mode: translate, lever: [0, 0, 1]}]",
     "operator[0].target"),
    ("pd_gains: {legs: {kp: -1.0, kd: 1.0}}", "pd_gains"),
    ("base: nonexistent", "shipped"),
    ("supervisor: {landing_speed: 0.0}", r"supervisor.landing_speed: 0.0 is not allowed; must be in (0, inf) m/s"),
    ("supervisor: {initial_state: LLS}", "supervisor.initial_state: 'LLS' is not allowed; must be one of CS, LBS, LS, RBS, RS"),
    ("supervisor: {landing_height: -0.01}", "supervisor.landing_height"),
    ("supervisor: {foot_clearance: -0.01}", "supervisor.foot_clearance"),
    ("method: hrpsys", "method: 'hrpsys' is not allowed; must be one of full, paper"),
])
def test_bad_fields_are_named(tmp_path, text, field):
    with pytest.raises(ScenarioError) as e:
        load_scenario(write(tmp_path, text))
    assert field in str(e.value)


def test_unknown_scenario_lists_the_shipped_ones():
    with pytest.raises(ScenarioError, match="standing"):
        load_scenario("no_such_scenario")


def test_the_paper_method_switches_off_everything_beyond_the_paper(tmp_path):
    """``method: paper`` keeps the paper's three reflexes and force distribution, the
    supervisor's states and the RMC's printed solve, and switches off every addition,
    whatever the scenario sets; the scenario itself is not changed."""
    full = load_scenario(write(tmp_path, "base: experiment2\nmethod: paper\nstabilizer: {foot: {enabled: false}}\n"))
    assert full.method == "paper" and full.stabilizer.step.enabled and full.governor.enabled
    paper = effective_scenario(full)
    assert paper is not full and full.stabilizer.step.enabled, "the loaded scenario is left as it was"
    st = paper.stabilizer
    assert st.enabled and st.inclination.enabled and st.zmp.enabled and st.force.enabled
    assert not st.foot.enabled, "the subsystem switches are kept as set"
    assert not (st.step.enabled or st.dcm.enabled or st.dcm.push or st.edge_freeze or st.joints.enabled)
    assert not paper.governor.enabled and not paper.rmc.limit_joints
    assert paper.rmc.idle_hands == "hold" and paper.rmc.rotation_weight == 1.0
    assert paper.supervisor.landing_height == 0.0 and paper.supervisor.foot_clearance == 0.0
    assert paper.supervisor.initial_state == "LBS" and paper.operator == full.operator
    assert effective_scenario(paper_method(full)).stabilizer.step.enabled is False
    standing = load_scenario("standing")
    assert effective_scenario(standing) is standing



def test_every_field_of_every_section_can_be_set_from_yaml(tmp_path):
    """A scenario file that sets every field of every section (to its default) is read
    back field by field as written."""
    import dataclasses
    from pydrake.common.yaml import yaml_dump
    from diagrams.scenario import Scenario, _config_fields
    defaults = Scenario()

    def plain(value):
        """A section (a config dataclass, nested ones included) as the dict a YAML file holds."""
        fields = _config_fields(type(value))
        return value if fields is None else {name: plain(getattr(value, name)) for name in fields}

    sections = {}
    for section in dataclasses.fields(Scenario):
        if _config_fields(type(getattr(defaults, section.name))) is not None:
            sections[section.name] = plain(getattr(defaults, section.name))
    assert {"plant", "stance", "supervisor", "governor", "stabilizer", "rmc"} <= set(sections)
    assert isinstance(sections["stabilizer"]["step"], dict), "the capture step's section is written out too"
    loaded = load_scenario(write(tmp_path, yaml_dump({"base": "standing", **sections})))
    wrong = [f"{section}.{name}" for section, values in sections.items() for name, value in values.items()
             if plain(getattr(getattr(loaded, section), name)) != value]
    assert not wrong


def _tilt_and_time_step(scenario):
    return scenario.ground_tilt_deg, scenario.plant.time_step, scenario.plant.discrete_contact_approximation


def test_a_scenario_crosses_to_a_worker_process_whole():
    """Parallel push sweeps and the fuzz campaign send scenarios to worker processes:
    Drake's MultibodyPlantConfig goes along as its YAML, exactly."""
    import pickle
    from concurrent.futures import ProcessPoolExecutor
    from pydrake.common.yaml import yaml_dump_typed
    s = load_scenario("standing")
    s.ground_tilt_deg = [3.0, 0.0]
    s.plant.time_step = 1.0 / 300.0
    s.plant.discrete_contact_approximation = "similar"
    assert yaml_dump_typed(pickle.loads(pickle.dumps(s))) == yaml_dump_typed(s)
    with ProcessPoolExecutor(1) as pool:
        assert pool.submit(_tilt_and_time_step, s).result() == ([3.0, 0.0], 1.0 / 300.0, "similar")
