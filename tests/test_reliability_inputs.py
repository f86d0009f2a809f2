"""The learner, CLI and file reproducers of the third reliability audit (issue 29).

One test per reproducer, named after the defect. Every demonstration here is synthesised (a
minimum-jerk reach, sines), labelled as such where it is made.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
import zipfile
from io import BytesIO

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, Trajectory
from dmpkit.cli import main
from dmpkit.data.io import FileFormatError, read_npz, write_csv
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.learning.rfwr import RFWR
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.primitives.rhythmic_online import OnlineRhythmicLearner
from dmpkit.primitives.streaming import RFWR_ROWS, StreamingDMP
from dmpkit.primitives.superposition import Superposition


def reach(n: int = 200, duration: float = 1.0) -> Trajectory:
    """Synthesised: a minimum-jerk reach on DOF 0, a bump out and back on DOF 1."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    return Trajectory(t, np.c_[minimum_jerk(s), 0.3 * np.sin(np.pi * s)])


@pytest.fixture
def demo_csv(tmp_path):
    path = tmp_path / "demo.csv"
    write_csv(path, reach())
    return path


@pytest.fixture
def model_json(tmp_path):
    path = tmp_path / "m.json"
    save_model(DiscreteDMP(20).fit(reach()), path)
    return path


# ---------------------------------------------------------------------------- M3


def _streamed_replay(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Stream a 10 s reach of ``n`` samples (positions only) into RFWR; replay at 10 ms."""
    demo = reach(n, 10.0)
    stream = StreamingDMP(DiscreteDMP(), 10.0, learner="rfwr", goal=demo.y[-1])
    stream.extend(demo.t, demo.y)
    out = stream.to_dmp().rollout(dt=0.01)
    truth = np.stack([np.interp(out.t, demo.t, demo.y[:, j]) for j in range(2)], axis=1)
    return out.y, truth


def test_streaming_rfwr_does_not_depend_on_the_sample_rate():
    """1e3, 1e4 and 1e5 samples of the same 10 s reach give the same replay to 0.5 % of the
    extent (before: 7.6 %, 122 % and 67 % off the demonstration)."""
    base, truth = _streamed_replay(1000)
    assert np.max(np.abs(base - truth)) < 0.1
    for n in (10_000, 100_000):
        replay, _ = _streamed_replay(n)
        assert np.max(np.abs(replay - base)) < 0.005, n
    assert RFWR_ROWS == 1000


@pytest.mark.slow
def test_streaming_rfwr_at_a_million_samples_matches_a_thousand():
    base, _ = _streamed_replay(1000)
    replay, _ = _streamed_replay(1_000_000)
    assert np.max(np.abs(replay - base)) < 0.005


# ---------------------------------------------------------------------------- M4, L8


def test_fit_output_equal_to_the_input_is_refused(demo_csv, tmp_path, capsys):
    before = demo_csv.read_bytes()
    assert main(["fit", str(demo_csv), "-o", str(demo_csv)]) == 1
    assert "is the input" in capsys.readouterr().err
    # Another spelling of the same path, and a hard link with the model suffix.
    other = tmp_path / "sub" / ".." / "demo.csv"
    (tmp_path / "sub").mkdir()
    assert main(["fit", str(demo_csv), "-o", str(other)]) == 1
    link = tmp_path / "link.json"
    os.link(demo_csv, link)
    assert main(["fit", str(demo_csv), "-o", str(link)]) == 1
    assert "is the input" in capsys.readouterr().err
    assert demo_csv.read_bytes() == before


@pytest.mark.parametrize(
    ("command", "output", "allowed"),
    [("fit", "o.txt", ".json"), ("plot", "p.jpg", ".png"), ("rollout", "r.json", ".csv or .npz")],
)
def test_output_with_a_wrong_suffix_is_refused(
    command, output, allowed, demo_csv, model_json, tmp_path, capsys
):
    source = demo_csv if command == "fit" else model_json
    out = tmp_path / output
    assert main([command, str(source), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"must end in {allowed}" in err
    assert not out.exists()


def test_rollout_into_a_closed_pipe_exits_zero(model_json, tmp_path):
    out = tmp_path / "r.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dmpkit.cli", "rollout", str(model_json), "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # `| true`: the reader is gone before dmpkit prints
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0, err
    assert "Broken pipe" not in err
    assert out.stat().st_size > 0


# ---------------------------------------------------------------------------- L1

_CACHE_CHILD = r"""
import resource, signal, warnings
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # else the limit kills instead of raising
resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))
import numpy as np
from dmpkit import DiscreteDMP
t = np.linspace(0.0, 1.0, 100)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    end = DiscreteDMP(10).fit(t, t**2).rollout().y[-1, 0]
    DiscreteDMP(12).fit(t, t**3).start().step(0.01)
print(round(end, 3), sum("compiled-kernel cache" in str(w.message) for w in caught))
"""


def test_numba_cache_under_a_file_size_limit_compiles_without_it(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run(
        [sys.executable, "-c", _CACHE_CHILD], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    end, warned = done.stdout.split()
    assert float(end) == pytest.approx(1.0, abs=5e-3)
    jit_off = os.environ.get("NUMBA_DISABLE_JIT", "") not in ("", "0")
    assert int(warned) == (0 if jit_off else 1)  # once, however many kernels failed


# ---------------------------------------------------------------------------- L2

_NPZ_CHILD = r"""
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (3 * 1024**3, 3 * 1024**3))
from dmpkit.data.io import FileFormatError, read_npz
try:
    read_npz(sys.argv[1])
except FileFormatError as exc:
    print("FileFormatError", exc)
except MemoryError as exc:
    print("MemoryError", exc)
"""


def _forged_npz(path) -> None:
    """Synthesised: a 200 KB y member whose header claims (1e9, 2) floats."""

    def member(data: np.ndarray, shape) -> bytes:
        out = BytesIO()
        header = {"descr": "<f8", "fortran_order": False, "shape": shape}
        np.lib.format.write_array_header_1_0(out, header)
        out.write(data.tobytes())
        return out.getvalue()

    t = np.linspace(0.0, 1.0, 100)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("t.npy", member(t, t.shape))
        archive.writestr("y.npy", member(np.zeros((12_800, 2)), (10**9, 2)))


def test_npz_header_claiming_more_than_the_file_holds_is_a_format_error(tmp_path):
    path = tmp_path / "forged.npz"
    _forged_npz(path)
    with pytest.raises(FileFormatError, match=r"forged\.npz.*header claims shape"):
        read_npz(path)
    done = subprocess.run(
        [sys.executable, "-c", _NPZ_CHILD, str(path)], capture_output=True, text=True, timeout=120
    )
    assert done.stdout.startswith("FileFormatError"), done.stdout + done.stderr[-1000:]
    assert str(path) in done.stdout


# ---------------------------------------------------------------------------- L4


def test_rollout_goal_out_of_range_blames_the_goal(model_json, tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["rollout", str(model_json), "--goal", "1e308", "1e308", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "goal" in err and "kernels" not in err


def test_trajectory_changed_in_place_names_y():
    demo = reach()
    demo.y[5, 0] = np.nan
    with pytest.raises(ValueError, match=r"t\.y contains NaN"):
        DiscreteDMP(10).fit(demo)
    with pytest.raises(ValueError, match=r"t\[0\]\.y contains NaN"):
        DiscreteDMP(10).fit([demo])
    with pytest.raises(ValueError, match=r"t\.y contains NaN"):
        RhythmicDMP(10).fit(demo, period=1.0)


def test_superposition_rest_string_names_rest():
    t = np.arange(0.0, 2.0, 0.002)
    beat = Trajectory(t, np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)])  # synthesised
    model = Superposition(RhythmicDMP(10).fit(beat, period=1.0))
    with pytest.raises(TypeError, match="rest must be numeric"):
        model.start(rest="ab")


def test_online_learner_repeated_time_names_t():
    learner = OnlineRhythmicLearner()
    learner.update(1.0, [0.0])
    with pytest.raises(ValueError, match=r"^t must increase.*got 1.0 after 1.0"):
        learner.update(1.0, [0.1])


# ---------------------------------------------------------------------------- L5


@pytest.mark.parametrize(
    ("make", "what"),
    [(lambda y: y + 1j, "real"), (lambda y: y > 0.5, "booleans"), (lambda y: y.astype(str), "str")],
)
def test_complex_bool_and_string_data_are_type_errors(make, what):
    demo = reach()
    t = np.arange(0.0, 2.0, 0.002)
    beat = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]  # synthesised
    positions = np.c_[demo.y, demo.y[:, :1]]
    angle = demo.t / 4.0
    quats = np.c_[np.cos(angle), np.zeros((demo.n_samples, 2)), np.sin(angle)]
    match = {"real": "must be real", "booleans": "must be numeric, got booleans"}.get(
        what, "must be numeric, got strings"
    )
    with pytest.raises(TypeError, match="y " + match):
        DiscreteDMP(10).fit(demo.t, make(demo.y))
    with pytest.raises(TypeError, match="y " + match):
        RhythmicDMP(10).fit(t, make(beat), period=1.0)
    with pytest.raises(TypeError, match="y " + match):
        RFWR().fit(demo.t[:, None], make(demo.y))
    with pytest.raises(TypeError, match="positions " + match):
        CartesianDMP(10).fit(demo.t, make(positions), quats)
    with pytest.raises(TypeError, match="quaternions " + match):
        CartesianDMP(10).fit(demo.t, positions, make(quats))
    with pytest.raises(TypeError, match="t " + match):
        DiscreteDMP(10).fit(make(demo.t), demo.y)


def test_filter_changes_and_cutoff_are_checked():
    model = DiscreteDMP(10).fit(reach())
    with pytest.raises(TypeError, match="filter_changes must be a bool"):
        model.start(filter_changes="yes")
    with pytest.raises(ValueError, match="cutoff"):
        RFWR(cutoff=-1).fit(np.linspace(0, 1, 20)[:, None], np.ones(20))


# ---------------------------------------------------------------------------- L6


def test_too_few_samples_for_a_streamed_model_are_refused():
    stream = StreamingDMP(DiscreteDMP(10), 1.0)
    stream.update(0.0, [0.0]).update(0.01, [0.1])
    with pytest.raises(ValueError, match="at least 3 samples, got 2"):
        stream.to_dmp()
    stream.update(0.02, [0.2])
    assert stream.to_dmp().n_dof_ == 1
    with pytest.raises(ValueError, match="at least 3 samples, got 0"):
        OnlineRhythmicLearner().to_dmp()


# ---------------------------------------------------------------------------- L7


def test_set_params_formulation_after_fit_refuses_the_stale_replay():
    demo = reach()
    model = DiscreteDMP(20).fit(demo)
    model.set_params(formulation="hoffmann2009")
    with pytest.raises(ValueError, match=r"formulation from 'minjerk' to 'hoffmann2009'.*fit"):
        model.rollout()
    model.fit(demo)
    np.testing.assert_allclose(model.rollout().y[-1], demo.y[-1], atol=1e-3)
    # Setting it back makes the weights current again; a fit-only parameter changes nothing.
    model.set_params(formulation="minjerk").set_params(formulation="hoffmann2009", ridge=1e-8)
    model.rollout()


def test_model_file_with_n_basis_unlike_its_weights_is_refused(model_json):
    data = json.loads(model_json.read_text())
    data["hyperparameters"]["n_basis"] = 7
    model_json.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"weights must have 7 columns.*got 20"):
        load_model(model_json)


def test_demonstration_at_a_huge_offset_warns():
    demo = reach()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        moderate = DiscreteDMP(30).fit(demo.t, demo.y + 1e9)
    out = moderate.rollout(dt=demo.t[1])
    assert np.max(np.abs(out.y - 1e9 - demo.y[: len(out.t)])) < 1e-3
    with pytest.warns(RuntimeWarning, match="offset of 1e\\+12.*subtract the offset"):
        DiscreteDMP(30).fit(demo.t, demo.y + 1e12)


@pytest.mark.parametrize(("signal", "warns"), [(2.0, False), (4.0, True)])
def test_online_learner_that_does_not_lock_warns(signal, warns):
    learner = OnlineRhythmicLearner(frequency=1.0)
    for t in np.arange(0.0, 10.0, 0.001):
        learner.update(t, [np.sin(2 * np.pi * signal * t)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        learner.to_dmp()
    locked = abs(learner.frequency - signal) < 0.05 * signal
    assert locked != warns
    assert any("has not locked" in str(w.message) for w in caught) == warns


def test_rfwr_on_inputs_in_a_tiny_range_learns_the_function():
    rng = np.random.default_rng(0)
    for scale in (1.0, 1e-3):
        X = rng.uniform(0.0, scale, (500, 1))
        model = RFWR().fit(X, np.sin(2 * np.pi * X[:, 0] / scale), random_state=0)
        grid = np.linspace(0.0, scale, 200)[:, None]
        error = model.predict(grid)[:, 0] - np.sin(2 * np.pi * grid[:, 0] / scale)
        rms = np.sqrt(np.mean(error**2))
        assert rms < 0.1, scale  # the mean would be off by 0.7
        np.testing.assert_array_less(model.centres_[:, 0], 1.01 * scale)  # user units


def test_l5_object_arrays_of_strings_or_bools_are_refused():
    t = np.linspace(0.0, 1.0, 50)
    y = np.c_[t, t**2]
    for bad in (y.astype(str).astype(object), (y > 0.5).astype(object)):
        with pytest.raises(TypeError, match="object array"):
            DiscreteDMP(10).fit(t, bad)
    # an object array of plain numbers is numbers
    DiscreteDMP(10).fit(t, y.astype(object))
