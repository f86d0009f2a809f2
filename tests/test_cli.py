"""The ``dmpkit`` command line: each subcommand, its help, and one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import Trajectory
from dmpkit.cli import main
from dmpkit.data.io import read_csv, read_npz, write_csv
from dmpkit.data.modelfile import load_model
from dmpkit.primitives.discrete import DEFAULT_FORMULATION


@pytest.fixture
def demo_csv(tmp_path: Path) -> Path:
    t = np.linspace(0, 1.0, 201)
    mj = minimum_jerk(t)
    traj = Trajectory(t, np.c_[mj, 0.5 * mj + 0.2 * np.sin(np.pi * t) ** 2])
    return write_csv(tmp_path / "demo.csv", traj, ["x", "y"])


def run(*argv: str) -> int:
    return main([str(a) for a in argv])


@pytest.mark.slow
def test_fit_rollout_info_plot(tmp_path, demo_csv, capsys):
    model_path = tmp_path / "m.json"
    assert run("fit", demo_csv, demo_csv, "-o", model_path, "--basis", "30") == 0
    assert "2 DOF, 30 kernels" in capsys.readouterr().out
    model = load_model(model_path)
    assert model.weights_.shape == (2, 30)

    out = tmp_path / "r.csv"
    assert run("rollout", model_path, "--goal", "2", "-1", "--dt", "0.01", "-o", out) == 0
    traj = read_csv(out)
    assert traj == model.rollout(goal=[2.0, -1.0], dt=0.01)
    # Vectors also as comma lists; NPZ output by suffix.
    npz = tmp_path / "r.npz"
    argv = ["rollout", model_path, "--start", "0.1,0.2", "--duration", "2", "-o", npz]
    assert run(*argv) == 0
    assert read_npz(npz) == model.rollout(start=[0.1, 0.2], duration=2.0)

    assert run("info", model_path) == 0
    info = capsys.readouterr().out
    for fragment in ("DiscreteDMP", "DOF, kernels    2, 30", DEFAULT_FORMULATION, "alpha_z"):
        assert fragment in info

    fig = tmp_path / "f.png"
    assert run("plot", model_path, demo_csv, out, "-o", fig) == 0
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fit_options_reach_the_model(tmp_path, demo_csv):
    path = tmp_path / "m.json"
    argv = ["fit", demo_csv, "-o", path, "--formulation", "schaal2003", "--learner", "lwr"]
    assert run(*argv) == 0
    model = load_model(path)
    assert (model.formulation, model.learner) == ("schaal2003", "lwr")


def test_forcing_weight_reaches_the_model(tmp_path, demo_csv, capsys):
    path = tmp_path / "m.json"
    assert run("fit", demo_csv, "-o", path, "--forcing-weight", "gcv") == 0
    model = load_model(path)
    assert model.forcing_weight == "gcv" and model.forcing_weight_.shape == (2,)
    assert run("info", path) == 0
    assert "forcing weights" in capsys.readouterr().out
    assert run("fit", demo_csv, "-o", path, "--forcing-weight", "1e-3") == 0
    assert load_model(path).forcing_weight == 1e-3


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["fit", "missing.csv", "-o", "m.json"], "missing.csv: No such file"),
        (["fit", "{bad}", "-o", "m.json"], "line 3: ragged row"),
        (["fit", "{demo}", "-o", "m.json", "--basis", "0"], "n_basis must be >= 1"),
        (["fit", "{demo}", "-o", "m.json", "--forcing-weight", "x"], "must be a number >= 0 or"),
        (["fit", "{demo}", "-o", "m.json", "--forcing-weight", "-1"], "forcing_weight must be"),
        (
            ["fit", "{demo}", "-o", "m.json", "--forcing-weight", "gcv", "--learner", "lwr"],
            "forcing_weight='gcv' chooses",
        ),
        (["fit", "{demo}", "-o", "m.json", "--rhythmic", "--forcing-weight", "gcv"],
         "discrete models only"),
        (["rollout", "{model}", "--goal", "1", "-o", "r.csv"], "goal must have 2 entries"),
        (["rollout", "{model}", "--goal", "a", "b", "-o", "r.csv"], "--goal must be numbers"),
        (["rollout", "{model}", "--duration", "-1", "-o", "r.csv"], "duration must be > 0"),
        (["rollout", "{model}", "-o", "r.txt"], "path must end in .csv or .npz"),
        (["info", "{demo}"], "not valid JSON"),
        (["plot", "{model}", "{one_dof}", "-o", "f.png"], "different numbers of DOF"),
        (["demo", "--shapes", "Nothing", "-o", "rep"], "unknown LASA shape"),
    ],
)
def test_errors_are_one_line_on_stderr(tmp_path, demo_csv, capsys, argv, fragment, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.csv").write_text("t,x\n0,1\n1,2,3\n")
    write_csv(tmp_path / "one.csv", Trajectory(np.arange(5.0), np.arange(5.0)))
    assert run("fit", demo_csv, "-o", tmp_path / "model.json") == 0
    capsys.readouterr()
    names = {
        "{bad}": "bad.csv",
        "{demo}": str(demo_csv),
        "{model}": "model.json",
        "{one_dof}": "one.csv",
    }
    status = run(*[names.get(a, a) for a in argv])
    err = capsys.readouterr().err
    assert status == 1
    assert err.count("\n") == 1 and err.startswith(f"dmpkit {argv[0]}: error: ")
    assert fragment in err, err
    assert "Traceback" not in err


def test_usage_errors_and_help(capsys):
    for argv in (["fit"], ["rollout", "m.json"], ["nonsense"], []):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error:" in err and "--help" in err
    for argv in ([], ["fit"], ["rollout"], ["plot"], ["info"], ["demo"]):
        with pytest.raises(SystemExit) as info:
            main([*argv, "--help"])
        assert info.value.code == 0
        assert "usage: dmpkit" in capsys.readouterr().out


@pytest.mark.slow
def test_installed_script_reports_errors_without_traceback(tmp_path):
    script = Path(sys.executable).parent / "dmpkit"
    if script.exists():
        command = [str(script)]
    else:
        command = [
            sys.executable,
            "-c",
            "import sys; from dmpkit.cli import main; sys.exit(main())",
        ]
    done = subprocess.run(
        [*command, "info", str(tmp_path / "nothing.json")], capture_output=True, text=True
    )
    assert done.returncode == 1
    assert done.stdout == ""
    assert done.stderr.strip().endswith("nothing.json: No such file or directory")
    assert done.stderr.count("\n") == 1


def test_the_parsers_names_are_the_packages():
    # The parser lists these names without importing the modules that define them.
    from dmpkit import cli
    from dmpkit.experiments.registry import experiment_names
    from dmpkit.learning.lwr import LEARNERS
    from dmpkit.primitives.formulations import FORMULATIONS

    assert cli.LEARNER_NAMES == LEARNERS
    assert cli.FORMULATION_NAMES == FORMULATIONS
    assert cli.EXPERIMENT_NAMES == experiment_names()


_IMPORTED = (
    "import sys, runpy; sys.argv = ['dmpkit', *sys.argv[1:]]\n"
    "try:\n    runpy.run_module('dmpkit.cli', run_name='__main__')\n"
    "except SystemExit as exc:\n    code = exc.code\n"
    "heavy = sorted(m for m in ('numpy', 'scipy', 'scipy.linalg', 'numba', 'importlib.metadata')"
    " if m in sys.modules)\nprint('IMPORTED', ' '.join(heavy))\n"
)


def _heavy_imports(*argv: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", _IMPORTED, *argv], capture_output=True, text=True, timeout=120
    ).stdout
    line = [row for row in out.splitlines() if row.startswith("IMPORTED")][-1]
    return set(line.split()[1:])


@pytest.mark.parametrize("formulation", ["minjerk", "schaal2003"])
def test_help_and_info_load_only_what_they_need(tmp_path, demo_csv, formulation):
    assert _heavy_imports("--help") == set()
    assert _heavy_imports("fit", "--help") == set()
    model_path = tmp_path / "m.json"
    assert run("fit", demo_csv, "-o", model_path, "--formulation", formulation) == 0
    # info checks the model without its compiled replay: no numba, no scipy.linalg (the
    # second-order phase of schaal2003 takes its time constant from scipy.special).
    imported = _heavy_imports("info", str(model_path))
    assert "numpy" in imported
    assert not imported & {"numba", "scipy.linalg"}, imported


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("widths", [1e308] * 10),
        ("widths", [1e-300] * 10),
        ("weights", [[1e300] * 10] * 2),
        ("weights", [[1e307] * 10] * 2),
        ("goal", [1e300, 1e300]),
        ("start", [-1e300, 1e300]),
        ("start_velocity", [1e300, 0.0]),
    ],
)
def test_info_refuses_what_loading_refuses(tmp_path, demo_csv, capsys, key, value):
    # info's check (the forcing term on the load's check grid, uncompiled) and the load's
    # replay agree on files whose every value passes the per-value checks.
    import json

    model_path = tmp_path / "m.json"
    assert run("fit", demo_csv, "-o", model_path, "--basis", "10") == 0
    capsys.readouterr()
    data = json.loads(model_path.read_text())
    data["learned"][key] = value
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    try:
        load_model(bad)
    except ValueError as exc:
        refused = str(exc)
    else:
        refused = None
    status = run("info", bad)
    err = capsys.readouterr().err
    if refused is None:
        assert status == 0, err
    else:
        assert status == 1
        assert err.startswith("dmpkit info: error: ") and err.count("\n") == 1, err
