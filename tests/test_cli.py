import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from diagrams.cli import main

HERE = Path(__file__).parent / "scenarios"


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "diagrams.cli", *args], capture_output=True, text=True,
                          cwd=Path(__file__).parent.parent, timeout=600)


@pytest.mark.parametrize("name, field", [("misspelt_field.yaml", "duraton"), ("negative_duration.yaml", "duration")])
def test_bad_scenario_exits_2_with_one_line_naming_the_field(name, field):
    r = run_cli("simulate", str(HERE / name))
    assert r.returncode == 2
    assert field in r.stderr
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_bad_duration_flag_exits_2(capsys):
    assert main(["simulate", "standing", "--duration", "-3"]) == 2
    assert "--duration" in capsys.readouterr().err


def test_simulate_writes_log_and_plot(tmp_path):
    log, plot = tmp_path / "s.npz", tmp_path / "s.png"
    assert main(["simulate", "standing", "--duration", "1", "--log", str(log), "--plot", str(plot), "--quiet"]) == 0
    data = np.load(log)
    assert data["zmp"].shape == (len(data["t"]), 2)
    assert np.allclose(np.diff(data["t"]), 0.005)
    assert plot.stat().st_size > 10_000


def test_fall_exits_1(tmp_path):
    push = tmp_path / "shove.yaml"
    push.write_text("base: standing\nduration: 3.0\n"
                    "disturbances: [{start: 0.5, end: 0.8, body: waist, force: [1500.0, 0.0, 0.0]}]\n")
    assert main(["simulate", str(push), "--quiet"]) == 1


def test_missing_output_folder_is_bad_input_before_the_run(tmp_path, capsys):
    assert main(["simulate", "standing", "--log", str(tmp_path / "no" / "such" / "s.npz")]) == 2
    assert "--log" in capsys.readouterr().err


def test_unknown_operator_target_exits_2_naming_it(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: standing\noperator:\n"
                   "  - {start: 0.0, end: 1.0, target: left_knee, mode: translate, lever: [0, 0, 1]}\n")
    r = run_cli("simulate", str(bad))
    assert r.returncode == 2 and "left_knee" in r.stderr and "Traceback" not in r.stderr


def test_lcm_operator_in_process(capsys):
    assert main(["simulate", "standing", "--lcm", "memq://", "--duration", "0.3", "--quiet"]) == 0


def test_lcm_refused_url_is_bad_input(capsys):
    # the suite runs with DRAKE_ALLOW_NETWORK=none: a multicast URL is refused, never opened
    assert main(["simulate", "standing", "--lcm", "udpm://239.255.76.67:7667", "--duration", "0.3"]) == 2
    assert "--lcm" in capsys.readouterr().err


@pytest.mark.slow
def test_push_reports_both_runs_and_plots(tmp_path, capsys):
    plot = tmp_path / "push.png"
    assert main(["push", "standing", "forward", "20", "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "standing: forward waist push of 20 N s in 0.1 s (0.66 x the ankle bound" in out, out
    for key in ("off", "on "):
        line = next(l for l in out.splitlines() if l.strip().startswith(f"stabilizer {key}"))
        assert "stood; ZMP error up to" in line and "back within 10 mm after" in line, line
    assert plot.stat().st_size > 10_000


@pytest.mark.slow
def test_push_that_fells_the_stabilized_robot_exits_1(capsys):
    assert main(["push", "standing", "forward", "100"]) == 1
    out = capsys.readouterr().out
    assert out.count("fell at t =") == 2, out


@pytest.mark.parametrize("args, needle", [(["standing", "forward", "-5"], "impulse"),
                                          (["standing", "forward", "5", "--push-duration", "0"], "--push-duration"),
                                          (["standing", "forward", "5", "--plot", "p.jpg"], "--plot")])
def test_push_bad_numbers_exit_2_naming_them(capsys, args, needle):
    assert main(["push", *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_push_bad_direction_is_refused_by_the_parser():
    r = run_cli("push", "standing", "up", "5")
    assert r.returncode == 2 and "invalid choice: 'up'" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_push_reports_a_capture_step(capsys):
    assert main(["push", "experiment1", "forward", "50"]) == 0
    out = capsys.readouterr().out
    off = next(l for l in out.splitlines() if "stabilizer off" in l)
    on = next(l for l in out.splitlines() if "stabilizer on" in l)
    assert "fell at t =" in off, out
    assert "stood" in on and "a capture step with the right foot" in on, out


@pytest.mark.slow
def test_push_reports_a_crossover_step(capsys):
    assert main(["push", "experiment1", "lateral", "20"]) == 0
    out = capsys.readouterr().out
    off, on = (line for line in out.splitlines() if "stabilizer o" in line)
    assert "fell" in off, out
    assert "stood" in on and "a crossover step with the right foot" in on, out


def test_push_directions_are_the_push_recovery_ones():
    from diagrams.cli import PUSH_DIRECTIONS
    from diagrams.push_recovery import DIRECTIONS
    assert set(PUSH_DIRECTIONS) == set(DIRECTIONS)


@pytest.mark.slow
def test_push_with_the_paper_method_has_no_capture_step_and_falls(capsys):
    """The push the full stack catches with a step (above) fells the paper's method alone."""
    assert main(["push", "experiment1", "forward", "50", "--method", "paper"]) == 1
    on = next(l for l in capsys.readouterr().out.splitlines() if "stabilizer on" in l)
    assert "fell at t =" in on and "capture step" not in on, on


def test_an_unknown_method_is_refused_by_the_parser():
    r = run_cli("simulate", "standing", "--method", "hrpsys")
    assert r.returncode == 2 and "--method" in r.stderr and "paper" in r.stderr
