"""Every script in ``examples/`` runs as it is, in an empty folder, and says what it should."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

# Every test here runs a simulation or a subprocess: the quick subset (-m "not slow") skips them.
pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))


def run_example(name: str, cwd: Path) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name)], cwd=cwd, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "Warning" not in done.stderr, done.stderr
    return done.stdout


def test_every_example_is_covered():
    assert {p.name for p in SCRIPTS} == {
        "learn_from_csv.py",
        "new_goal.py",
        "control_loop.py",
        "save_and_load.py",
        "noisy_encoders.py",
        "neural_dmp.py",
    }


def test_learn_from_csv(tmp_path):
    out = run_example("learn_from_csv.py", tmp_path)
    assert (tmp_path / "demo.csv").exists()
    error = float(re.search(r"RMS reproduction error: ([\d.]+) %", out).group(1))
    assert error < 1.0


def test_new_goal(tmp_path):
    out = run_example("new_goal.py", tmp_path)
    assert out.count("goal [") == 3


def test_control_loop_coupling_keeps_clear_of_the_obstacle(tmp_path):
    out = run_example("control_loop.py", tmp_path)
    closest = dict(
        re.findall(r"(with|without) coupling\s*: closest approach to the obstacle ([-+.\d]+)", out)
    )
    assert float(closest["without"]) < 0 < float(closest["with"])


def test_save_and_load(tmp_path):
    out = run_example("save_and_load.py", tmp_path)
    assert "identical replay: True" in out
    assert (tmp_path / "reach.json").exists()


def test_noisy_encoders_gcv_comes_closer_with_smaller_accelerations(tmp_path):
    out = run_example("noisy_encoders.py", tmp_path)
    found = re.findall(r"=(\S+)\s*: ([\d.]+) mrad from the clean movement, peak acceleration "
                       r"([\d.]+) times", out)
    (_, fixed_error, fixed_peak), (_, gcv_error, gcv_peak) = found
    assert float(gcv_error) < float(fixed_error) and float(gcv_peak) < float(fixed_peak)


def test_neural_dmp_learns_the_contexts(tmp_path):
    pytest.importorskip("jax", reason="the autodiff extra (jax) is not installed")
    out = run_example("neural_dmp.py", tmp_path)
    initial = float(re.search(r"initial loss: (\S+)", out).group(1))
    train, held_out = map(float, re.search(r"final loss: (\S+) \(training\), (\S+)", out).groups())
    # Both fall well below the untrained network's loss; held-out contexts were never trained on.
    assert train < 0.01 * initial and held_out < 0.1 * initial
    assert (tmp_path / "neural_dmp_learning_curve.png").stat().st_size > 1000


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_examples_have_a_docstring(script):
    assert script.read_text().startswith('"""')
