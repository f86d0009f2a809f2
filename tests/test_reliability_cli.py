"""Every subcommand on every malformed input and extreme argument: one line on stderr, a non-zero
exit status, never a traceback; every model type through fit, rollout, plot and info."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, Trajectory
from dmpkit.cli import main
from dmpkit.data.io import read_csv, write_csv, write_npz
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP


def reach() -> Trajectory:
    t = np.linspace(0.0, 1.0, 200)
    s = minimum_jerk(t)
    return Trajectory(t, np.c_[s, s**2])


def beat() -> Trajectory:
    t = np.arange(0.0, 4.0, 0.002)
    return Trajectory(t, np.c_[np.sin(2 * np.pi * t / 0.8), np.cos(2 * np.pi * t / 0.8)])


def _malformed(folder) -> dict[str, str]:
    """Every malformed file of the reliability report, by a short name."""
    files = {}

    def put(name, data: bytes):
        path = folder / name
        path.write_bytes(data)
        files[name] = str(path)

    good_npz = write_npz(folder / "good.npz", reach()).read_bytes()
    put("cut.npz", good_npz[:300])
    np.savez(folder / "zero_dof.npz", t=np.arange(4.0), y=np.zeros((4, 0)))
    np.savez(folder / "complex.npz", t=np.arange(4.0), y=np.zeros((4, 1)) + 1j)
    np.savez(folder / "dup.npz", t=np.arange(4.0), y=np.zeros((4, 2)), names=np.array(["a", "a"]))
    for name in ("zero_dof.npz", "complex.npz", "dup.npz"):
        files[name] = str(folder / name)
    model = DiscreteDMP(10).fit(reach())
    save_model(model, folder / "base.json")
    text = (folder / "base.json").read_text()
    put("huge_number.json", text.replace('"duration": 1.0', '"duration": 1' + "0" * 400).encode())
    put("deep.json", b"[" * 100000 + b"]" * 100000)
    put("cut.json", text[:300].encode())
    put("empty.json", b"")
    put("latin1.json", text.replace("dmpkit-model", "dmpkit-modèl").encode("latin-1"))
    data = json.loads(text)
    data["learned"]["widths"] = [1e308] * 10
    put("wide.json", json.dumps(data).encode())
    data = json.loads(text)
    data["hyperparameters"]["n_basis"] = 10**30
    put("n_basis.json", json.dumps(data).encode())
    put("latin1.csv", "# mesuré\nt,x\n0,1\n1,2\n2,3\n".encode("latin-1"))
    put("quote.csv", b't,x\n0,1\n1,"2\n2,3\n')
    write_csv(folder / "full.csv", reach())
    lines = (folder / "full.csv").read_text().splitlines(keepends=True)
    # A copy cut short of a file in the earlier format, whose first line counts its samples (the
    # files written now are plain CSV: the atomic write is their guard, see docs/files.md).
    count = f"# dmpkit trajectory: {len(lines) - 1} samples\n"
    put("cut.csv", (count + "".join(lines[:100])).encode())
    put("binary.csv", bytes(range(256)) * 4)
    put("nan.csv", b"t,x\n0,1\n1,nan\n2,3\n")
    return files


SUBCOMMANDS = {
    "fit": lambda f, out: ["fit", f, "-o", str(out / "m.json")],
    "fit --rhythmic": lambda f, out: ["fit", "--rhythmic", f, "-o", str(out / "m.json")],
    "rollout": lambda f, out: ["rollout", f, "-o", str(out / "r.csv")],
    "plot": lambda f, out: ["plot", f, "-o", str(out / "f.png")],
    "info": lambda f, out: ["info", f],
}


def _one_line_failure(capsys, argv, command):
    status = main(argv)
    captured = capsys.readouterr()
    err = captured.err
    assert status != 0, (argv, captured.out)
    assert err.count("\n") == 1, err
    assert err.startswith(f"dmpkit {command}: error: ")
    assert "Traceback" not in err
    return err


@pytest.mark.slow
def test_every_subcommand_on_every_malformed_input(tmp_path, capsys):
    files = _malformed(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    for name, path in files.items():
        for label, make in SUBCOMMANDS.items():
            err = _one_line_failure(capsys, make(path, out), label.split()[0])
            if label != "fit --rhythmic" or not name.endswith(".json"):
                # The message names the file (a rhythmic fit of a .json file is refused by
                # its suffix, which names it too).
                assert name in err or "unknown trajectory suffix" in err, (label, name, err)
    assert sorted(p.name for p in out.iterdir()) == []  # nothing half-written


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["rollout", "{model}", "--duration", "1e300", "-o", "r.csv"], "would need about"),
        (["rollout", "{model}", "--dt", "1e-300", "-o", "r.csv"], "would need about"),
        (["rollout", "{model}", "--dt", "1e-9", "--t-end", "1e7", "-o", "r.csv"], "larger dt"),
        (["rollout", "{model}", "--duration", "1e-12", "--t-end", "0.02", "-o", "r.csv"],
         "at least 20 steps"),
        (["rollout", "{model}", "--dt", "nan", "-o", "r.csv"], "dt must be finite"),
        (["rollout", "{model}", "--frequency", "2", "-o", "r.csv"], "--frequency does not apply"),
        (["rollout", "{beat}", "--goal", "1", "2", "-o", "r.csv"], "--goal does not apply"),
        (["rollout", "{beat}", "--frequency", "1e4", "-o", "r.csv"], "samples per cycle"),
        (["plot", "{model}", "--dpi", "100000", "-o", "f.png"], "--dpi must be between"),
        (["fit", "{demo}", "--basis", "100000", "-o", "m.json"], "n_basis must be at most"),
        (["fit", "{demo}", "--period", "1", "-o", "m.json"], "add --rhythmic"),
        (["fit", "--rhythmic", "{beat_csv}", "--period", "0.0015", "-o", "m.json"],
         "0.75 samples per cycle"),
        (["fit", "--rhythmic", "{beat_csv}", "--period", "1e-9", "-o", "m.json"],
         "at least 20 are needed"),
        (["fit", "--rhythmic", "{beat_csv}", "--learner", "rfwr", "-o", "m.json"],
         "--learner must be one of"),
        (["fit", "--rhythmic", "{beat_csv}", "{beat_csv}", "-o", "m.json"],
         "from one demonstration"),
        (["fit", "--rhythmic", "{demo}", "-o", "m.json"], "period"),
        (["fit", "{demo}", "-o", "nowhere/m.json"], "nowhere/m.json: not written"),
    ],
)
def test_extreme_arguments_are_one_line_errors(tmp_path, capsys, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    write_csv(tmp_path / "demo.csv", reach())
    write_csv(tmp_path / "beat.csv", beat())
    save_model(DiscreteDMP(10).fit(reach()), tmp_path / "model.json")
    save_model(RhythmicDMP().fit(beat()), tmp_path / "beat.json")
    names = {"{model}": "model.json", "{beat}": "beat.json", "{demo}": "demo.csv",
             "{beat_csv}": "beat.csv"}
    err = _one_line_failure(capsys, [names.get(a, a) for a in argv], argv[0])
    assert fragment in err, err


@pytest.mark.slow
def test_rhythmic_models_through_fit_rollout_plot_and_info(tmp_path, capsys):
    demo = tmp_path / "beat.csv"
    write_csv(demo, beat())
    model_path = tmp_path / "beat.json"
    assert main(["fit", "--rhythmic", str(demo), "-o", str(model_path)]) == 0
    assert "RhythmicDMP (2 DOF, 25 kernels, period 0.8 s (estimated)" in capsys.readouterr().out
    model = load_model(model_path)
    assert abs(model.period_ - 0.8) < 1e-3
    assert main(["fit", "--rhythmic", str(demo), "--period", "0.8", "--basis", "15",
                 "-o", str(model_path)]) == 0
    model = load_model(model_path)
    assert model.period_ == 0.8 and model.weights_.shape == (2, 15)
    out = tmp_path / "r.csv"
    argv = ["rollout", str(model_path), "--frequency", "2.5", "--amplitude", "0.5", "1",
            "--baseline", "0.1,0.2", "--phase", "1.0", "--t-end", "1.2", "--dt", "0.002",
            "-o", str(out)]
    assert main(argv) == 0
    expected = model.rollout(frequency=2.5, amplitude=[0.5, 1.0], baseline=[0.1, 0.2], phase=1.0,
                             t_end=1.2, dt=0.002)
    np.testing.assert_array_equal(read_csv(out).y, expected.y)
    capsys.readouterr()
    assert main(["info", str(model_path)]) == 0
    info = capsys.readouterr().out
    for fragment in ("RhythmicDMP", "DOF, kernels    2, 15", "period          0.8",
                     "frequency ratios [1, 1]", "min_periodicity"):
        assert fragment in info, info
    fig = tmp_path / "f.png"
    assert main(["plot", str(model_path), str(demo), "-o", str(fig)]) == 0
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_debug_shows_the_traceback_and_the_default_does_not(tmp_path):
    missing = str(tmp_path / "deep.json")
    (tmp_path / "deep.json").write_bytes(b"[" * 100000)
    command = [sys.executable, "-m", "dmpkit.cli"]
    plain = subprocess.run([*command, "info", missing], capture_output=True, text=True, timeout=60)
    assert plain.returncode == 1 and plain.stderr.count("\n") == 1
    assert "Traceback" not in plain.stderr
    debug = subprocess.run(
        [*command, "--debug", "info", missing], capture_output=True, text=True, timeout=60
    )
    assert debug.returncode == 1 and "Traceback" in debug.stderr
    assert debug.stderr.strip().splitlines()[-1] == plain.stderr.strip()
    # A model whose numbers overflow: numpy's floating-point warnings do not reach the user,
    # only the one line naming the cause.
    files = _malformed(tmp_path)
    done = subprocess.run(
        [*command, "rollout", files["wide.json"], "-o", str(tmp_path / "r.csv")],
        capture_output=True, text=True, timeout=60,
    )
    assert done.returncode == 1 and done.stderr.count("\n") == 1, done.stderr
    assert "wide.json" in done.stderr


def test_an_unexpected_internal_error_is_one_line_too(tmp_path, capsys, monkeypatch):
    import dmpkit.cli as cli

    def broken(args):
        raise KeyError("start")

    monkeypatch.setattr(cli, "cmd_info", broken)
    parser_func = cli.build_parser
    monkeypatch.setattr(
        cli, "build_parser",
        lambda: _with_info(parser_func(), broken),
    )
    err = _one_line_failure(capsys, ["info", "x.json"], "info")
    assert "internal error: KeyError" in err and "--debug" in err


def _with_info(parser, func):
    for action in parser._subparsers._group_actions:
        action.choices["info"].set_defaults(func=func)
    return parser


_NUMBERS = st.sampled_from(
    ["0", "-1", "1e-300", "1e-12", "1e-9", "0.001", "0.5", "1", "2", "1e7", "1e300", "nan",
     "inf", "-inf", "1e999", "abc"]
)


@pytest.mark.slow
@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    option=st.sampled_from(["--dt", "--duration", "--t-end", "--period", "--frequency", "--phase",
                            "--goal", "--start", "--amplitude", "--baseline"]),
    value=_NUMBERS,
    rhythmic=st.booleans(),
)
def test_random_rollout_arguments_exit_cleanly(tmp_path, capsys, option, value, rhythmic):
    model = tmp_path / ("beat.json" if rhythmic else "reach.json")
    if not model.exists():
        save_model(RhythmicDMP().fit(beat()) if rhythmic else DiscreteDMP(10).fit(reach()), model)
    vector = option in ("--goal", "--start", "--amplitude", "--baseline")
    argv = ["rollout", str(model), option, *([value, value] if vector else [value]),
            "-o", str(tmp_path / "r.csv")]
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse: a value that is not a number
        status = exc.code
    captured = capsys.readouterr()
    if status == 0:
        assert read_csv(tmp_path / "r.csv").n_samples >= 2
    else:
        assert status in (1, 2) and captured.err.count("\n") == 1, captured.err
        assert "Traceback" not in captured.err


def test_a_rollout_too_short_for_a_trajectory_file_is_refused_in_one_line(tmp_path, capsys):
    """One step (2 samples) would make a file read_csv refuses: the CLI says so instead."""
    model = tmp_path / "reach.json"
    save_model(DiscreteDMP(10).fit(reach()), model)
    out = tmp_path / "r.csv"
    status = main(["rollout", str(model), "--t-end", "0.001", "--dt", "0.001", "-o", str(out)])
    err = capsys.readouterr().err
    assert status != 0 and err.count("\n") == 1 and "at least 3 samples" in err, err
    assert not out.exists()
    assert main(["rollout", str(model), "--t-end", "0.002", "--dt", "0.001", "-o", str(out)]) == 0
    assert read_csv(out).n_samples == 3
