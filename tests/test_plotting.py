"""The plotting functions on a small synthetic log (no simulation)."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from diagrams import plotting  # noqa: E402


def synthetic_log(n: int = 200, *, lift: bool = True) -> dict:
    """All log keys, 5 ms samples: LBS, then (``lift``) LS from sample 120 while the
    right foot rises; the right foot also moves in x from sample 20."""
    t = 0.005 * np.arange(1, n + 1)
    k = np.arange(n)
    z3, z6 = np.zeros((n, 3)), np.zeros((n, 6))
    twists = np.zeros((n, 36))
    twists[20:100, plotting.RIGHT_FOOT_VX] = 0.05
    twists[:60, plotting.RIGHT_FOOT_VZ] = -0.025
    twists[100:, plotting.RIGHT_FOOT_VZ] = 0.025
    p_l = np.tile([0.0, 0.095, 0.0], (n, 1))
    p_r = np.tile([0.08, -0.11, 0.0], (n, 1))
    p_r[20:, 0] += 0.05 * (t[20:] - t[20])
    states = np.array(["LBS"] * n)
    if lift:
        states[120:] = "LS"
        p_r[120:, 2] = 0.025 * (t[120:] - t[120])
    reasons = np.array([""] * 60 + ["lift waits: right foot still loaded"] * 60 + [""] * (n - 120))
    zmp = np.column_stack([0.01 + 0.002 * np.sin(k / 10), 0.09 + 0.002 * np.cos(k / 10)])
    com = np.column_stack([zmp, np.full(n, 0.8)])
    wrench_l, wrench_r = z6.copy(), z6.copy()
    wrench_l[:, 5] = np.linspace(300, 600, n)
    wrench_r[:, 5] = np.linspace(300, 0, n)
    return {
        "t": t, "zmp": zmp, "com": com, "com_ref": com + 0.001, "r_ref": com.copy(),
        "zmp_ref": zmp.copy(), "support_state": states, "supervisor_reason": reasons,
        "wrench_l": wrench_l, "wrench_r": wrench_r,
        "fz_l": wrench_l[:, 5].copy(), "fz_r": wrench_r[:, 5].copy(),
        "p_l_sole": p_l, "p_r_sole": p_r, "p_waist": np.tile([0.0, 0.0, 0.75], (n, 1)) + 0.001 * z3,
        "rpy_l_sole": z3.copy(), "rpy_r_sole": z3.copy(), "rpy_waist": z3.copy(),
        "operator_twists": twists, "lever_raw": z6.copy(), "q_ref": np.zeros((n, 30)),
        "momentum_ref": z6.copy(),
    }


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def labels(fig: Figure) -> list[list[str]]:
    return [ax.get_legend_handles_labels()[1] for ax in fig.axes]


def test_overview_figure():
    fig = plotting.overview_figure(synthetic_log(), title="synthetic")
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 6
    lab = labels(fig)
    assert lab[0] == ["right_foot vx", "right_foot vz"]   # only the nonzero linear commands
    assert {"left sole x", "right sole x", "waist x"} <= set(lab[1])
    assert {"ZMP x (measured)", "CoM x (measured)", "CoM x (reference)", "r_ref x"} <= set(lab[2])
    assert {"ZMP y (measured)", "CoM y (measured)", "CoM y (reference)", "r_ref y"} <= set(lab[3])
    assert "50 N threshold" in lab[4]
    assert "supervisor reason changes" in lab[5]
    assert [t.get_text() for t in fig.axes[5].get_yticklabels()] == list(plotting.SUPPORT_STATES)
    assert fig._suptitle.get_text() == "synthetic"


def test_overview_without_commands():
    log = synthetic_log()
    log["operator_twists"][:] = 0.0
    fig = plotting.overview_figure(log)
    assert labels(fig)[0] == []


def experiment1_like(log: dict) -> dict:
    """Only the right foot's x command, as in Experiment 1."""
    log["operator_twists"][:, plotting.RIGHT_FOOT_VZ] = 0.0
    log["zmp"][20] += [0.003, -0.004]
    return log


def test_fig7_figure():
    fig = plotting.fig7_figure(experiment1_like(synthetic_log()))
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 4
    lab = labels(fig)
    assert lab[0][0].startswith("right foot x")
    assert lab[1][0].startswith("waist x")
    for ax_labels, name in ((lab[2], "ZMP x"), (lab[3], "ZMP y")):
        assert ax_labels[0].startswith(name)
        assert "±15 mm band" in ax_labels
    # Relative to the start of the foot motion (sample 20): zero there.
    for ax in fig.axes:
        assert ax.get_lines()[0].get_ydata()[20] == pytest.approx(0.0)
    for ax in fig.axes[2:]:   # the ZMP, bumped at sample 20, is not zero just before
        assert ax.get_lines()[0].get_ydata()[19] != pytest.approx(0.0)


def test_fig9_figure():
    fig = plotting.fig9_figure(synthetic_log())
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 5
    lab = labels(fig)
    assert lab[0] == ["right foot vz command"]
    assert {"left sole polygon", "r_ref y", "CoM y (measured)", "ZMP y (measured)"} <= set(lab[1])
    assert {"left sole polygon", "r_ref x", "CoM x (measured)", "ZMP x (measured)"} <= set(lab[2])
    assert "support state" in lab[3]
    assert "50 N threshold" in lab[4]


def test_criteria():
    log = experiment1_like(synthetic_log())
    c1 = plotting.experiment1_criteria(log)
    assert c1["motion_start"] == pytest.approx(log["t"][20])
    assert c1["foot_x_travel"] == pytest.approx(0.05 * (log["t"][-1] - log["t"][20]))
    assert 4.0 < c1["zmp_max_dev_mm"] < 10.0 and c1["zmp_within_band"]
    log = synthetic_log()
    c2 = plotting.experiment2_criteria(log)
    assert c2["t_lbs_to_ls"] == pytest.approx(log["t"][120])
    assert c2["max_lift"] == pytest.approx(0.025 * (log["t"][-1] - log["t"][120]))
    assert c2["zmp_inside_left_sole"] is True
    c2 = plotting.experiment2_criteria(synthetic_log(lift=False))
    assert c2["t_lbs_to_ls"] is None and c2["zmp_inside_left_sole"] is None


@pytest.mark.parametrize("scenario, extra", [("", None), ("standing", None),
                                             ("experiment1", "fig7"), ("experiment2", "fig9")])
def test_plot_log_writes_pngs(tmp_path, scenario, extra):
    out = tmp_path / "run.png"
    written = plotting.plot_log(synthetic_log(), str(out), title="t", scenario_name=scenario)
    expected = [out] + ([tmp_path / f"run_{extra}.png"] if extra else [])
    assert written == [str(p) for p in expected]
    for p in expected:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(tmp_path.iterdir()) == sorted(expected)
    assert plt.get_fignums() == []   # plot_log closes what it made


@pytest.mark.slow
def test_capture_step_figure(tmp_path):
    from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
    from diagrams.push_recovery import push_scenario
    result = simulate(MakeHumanoidDiagram(push_scenario("experiment1", "forward", 50.0, stabilizer=True,
                                                        push_start=0.5, settle=1.5)))
    fig = plotting.capture_step_figure(result.log, title="t")
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "right sole origin (swing foot)" in labels and "landing point (sole origin)" in labels
    # the joint speed panel: the fastest joint, measured and commanded, against the 6 rad/s limit
    # (commanded within it; measured up to 5 % over, the swing leg's PD overshooting its command)
    measured, commanded, limit = fig.axes[3].get_lines()
    assert limit.get_ydata()[0] == 6.0
    assert 3.0 < np.max(measured.get_ydata()) < 6.6 and np.max(commanded.get_ydata()) <= 6.0 + 1e-9
    plt.close(fig)
    old_log = {k: v for k, v in result.log.items() if k != "v_joints"}
    fig = plotting.capture_step_figure(old_log)
    assert len(fig.axes) == 3, "a log without joint velocities has no speed panel"
    plt.close(fig)
    out = plotting.plot_capture_step(result.log, tmp_path / "step.png")
    assert (tmp_path / "step.png").stat().st_size > 20_000 and out.endswith("step.png")
    no_step = dict(result.log)
    no_step["capture_step_state"] = np.zeros_like(result.log["capture_step_state"])
    with pytest.raises(ValueError, match="no capture step"):
        plotting.capture_step_figure(no_step)


def test_recovery_profile_figure(tmp_path):
    """One line per case at its pushes' fractions of the maximum: steps filled, a push
    not back and a fall at the top of the axis."""
    inf = float("inf")
    rows = [{"case": "CS", "direction": "forward", "on": 60.0, "profile": [
        {"impulse": 30.0, "fell": False, "stepped": False, "recovery": 0.8},
        {"impulse": 45.0, "fell": False, "stepped": True, "recovery": 1.4},
        {"impulse": 54.0, "fell": False, "stepped": True, "recovery": inf},
        {"impulse": 60.0, "fell": True, "stepped": True, "recovery": inf}]}]
    fig = plotting.recovery_profile_figure(rows)
    ax = fig.axes[0]
    line = ax.get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), [50.0, 75.0, 90.0])        # the survived pushes
    np.testing.assert_allclose(line.get_ydata(), [0.8, 1.4, 3.2])
    stepped, plain, not_back, fell = ax.get_lines()[1:5]
    np.testing.assert_allclose(stepped.get_xdata(), [75.0])
    np.testing.assert_allclose(plain.get_xdata(), [50.0])
    np.testing.assert_allclose(not_back.get_xdata(), [90.0])
    np.testing.assert_allclose(fell.get_xdata(), [100.0])
    assert "CS forward (max 60 N s)" in ax.get_legend_handles_labels()[1]
    plt.close(fig)
    out = plotting.plot_recovery_profile(rows, tmp_path / "profile.png")
    assert (tmp_path / "profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.endswith("profile.png")


def test_recovery_sweep_figure(tmp_path):
    """The sweep's pushes in multiples of the stabilizer-off maximum, with 1.5 x off marked."""
    inf = float("inf")
    rows = [{"case": "LS", "direction": "lateral", "off": 20.0, "on": 40.0, "sweep": [
        {"impulse": 20.0, "fell": False, "stepped": True, "recovery": 1.0},
        {"impulse": 30.0, "fell": False, "stepped": True, "recovery": 1.8},
        {"impulse": 40.0, "fell": True, "stepped": True, "recovery": inf}]}]
    fig = plotting.recovery_sweep_figure(rows)
    ax = fig.axes[0]
    line = ax.get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), [1.0, 1.5])
    np.testing.assert_allclose(line.get_ydata(), [1.0, 1.8])
    assert any(list(l.get_xdata()) == [1.5, 1.5] for l in ax.get_lines())       # the 1.5 x off line
    assert "LS lateral (off 20, on 40 N s)" in ax.get_legend_handles_labels()[1]
    plt.close(fig)
    out = plotting.plot_recovery_sweep(rows, tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.endswith("sweep.png")
