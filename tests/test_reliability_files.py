"""Reliability of files: atomic writes under a full disk, malformed and foreign files refused
with one FileFormatError naming file and problem, the NPZ reader held to the CSV reader's rules."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, Trajectory
from dmpkit.data.io import (
    FileFormatError,
    WriteError,
    atomic_write,
    read_csv,
    read_npz,
    write_csv,
    write_npz,
)
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP


def reach(n: int = 200, n_dof: int = 2) -> Trajectory:
    t = np.linspace(0.0, 1.0, n)
    s = minimum_jerk(t)
    return Trajectory(t, np.column_stack([s * (j + 1) for j in range(n_dof)]))


# ---------------------------------------------------------------------- atomic writes

LIMITED = textwrap.dedent(
    """
    import resource, sys
    import numpy as np
    from dmpkit import DiscreteDMP, Trajectory
    from dmpkit.data.io import write_csv, write_npz
    from dmpkit.data.modelfile import save_model
    t = np.linspace(0.0, 1.0, 1001)
    traj = Trajectory(t, np.c_[t, t ** 2])
    model = DiscreteDMP(50).fit(traj)
    model.rollout()  # compiled kernels cached before the limit: only our writes are tested
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
    what, path = sys.argv[1], sys.argv[2]
    try:
        if what == "csv":
            write_csv(path, traj)
        elif what == "npz":
            write_npz(path, traj)
        else:
            save_model(model, path)
    except OSError as exc:
        print(f"{type(exc).__name__}: {exc}")
        sys.exit(3)
    """
)


def _limited(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", LIMITED, *argv], capture_output=True, text=True, timeout=120
    )


@pytest.mark.slow
@pytest.mark.parametrize(("what", "name"), [("csv", "old.csv"), ("npz", "old.npz"),
                                            ("model", "old.json")])
def test_a_write_that_hits_the_file_size_limit_leaves_the_old_file_byte_identical(
    tmp_path, what, name
):
    target = tmp_path / name
    old = b"the previous content, which must survive\n" * 3
    target.write_bytes(old)
    done = _limited(what, str(target))
    assert done.returncode == 3, done.stderr
    assert target.read_bytes() == old
    message = done.stdout.strip()
    assert message.count("\n") == 0
    assert message.startswith("WriteError: ") and str(target) in message
    assert "File too large" in message and "unchanged" in message
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]  # no temporary file left


@pytest.mark.slow
def test_cli_fit_over_an_existing_model_with_a_full_disk_keeps_the_old_model(tmp_path):
    demo, model = tmp_path / "demo.csv", tmp_path / "model.json"
    write_csv(demo, reach(1001))
    save_model(DiscreteDMP(5).fit(reach()), model)
    old = model.read_bytes()
    # The kernels are compiled (and numba's cache written) before the limit, so that only
    # dmpkit's own writes meet it.
    script = (
        "import resource, sys; from dmpkit.cli import main; "
        f"main(['fit', {str(demo)!r}, '-o', {str(tmp_path / 'warm.json')!r}]); "
        f"main(['rollout', {str(model)!r}, '-o', {str(tmp_path / 'warm.csv')!r}]); "
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096)); sys.exit(main(sys.argv[1:]))"
    )
    for argv in (["fit", str(demo), "-o", str(model)],
                 ["rollout", str(model), "-o", str(demo)]):
        before = {p: p.read_bytes() for p in (demo, model)}
        done = subprocess.run(
            [sys.executable, "-c", script, *argv], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 1
        err = done.stderr
        assert err.count("\n") == 1 and "Traceback" not in err
        assert "not written (File too large)" in err and argv[-1] in err
        assert {p: p.read_bytes() for p in (demo, model)} == before
    assert model.read_bytes() == old


def test_atomic_write_keeps_permissions_and_reports_a_missing_folder(tmp_path):
    target = tmp_path / "f.txt"
    target.write_text("old")
    os.chmod(target, 0o640)
    atomic_write(target, "new")
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o640
    with pytest.raises(WriteError, match=r"nowhere/f\.txt: not written"):
        atomic_write(tmp_path / "nowhere" / "f.txt", b"x")

    def failing(fh):
        fh.write(b"half")
        raise RuntimeError("the writer failed")

    with pytest.raises(RuntimeError):
        atomic_write(target, failing)
    assert target.read_text() == "new" and len(list(tmp_path.iterdir())) == 1


def test_a_csv_cut_at_a_line_boundary_is_refused_not_read_short(tmp_path):
    # Files written before plain CSV begin with a count line; the reader still checks it.
    path = tmp_path / "cut.csv"
    write_csv(path, reach(1001))
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("# dmpkit trajectory: 1001 samples\n" + "".join(lines[:301]))  # 300 samples
    with pytest.raises(FileFormatError, match="holds 300 samples where its first line announces"):
        read_csv(path)


# ---------------------------------------------------------------------- encodings


def test_utf8_with_bom_is_read_and_latin1_is_refused_naming_the_file(tmp_path):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbft,x\n0,1\n1,2\n2,3\n")
    assert read_csv(bom).y[:, 0].tolist() == [1.0, 2.0, 3.0]
    latin = tmp_path / "latin.csv"
    latin.write_bytes("# mesuré\nt,x\n0,1\n1,2\n2,3\n".encode("latin-1"))
    with pytest.raises(FileFormatError, match=r"latin.csv: not UTF-8 text: byte 0xe9"):
        read_csv(latin)
    model = tmp_path / "m.json"
    save_model(DiscreteDMP(5).fit(reach()), model)
    model.write_bytes(b"\xef\xbb\xbf" + model.read_bytes())
    assert load_model(model).weights_.shape == (2, 5)
    bad = tmp_path / "bad.json"
    bad.write_bytes(model.read_bytes()[3:].replace(b'"model"', b'"mod\xe8l"', 1) + b" \xe9")
    with pytest.raises(FileFormatError, match=r"bad\.json: not UTF-8"):
        load_model(bad)


def test_unterminated_quote_is_named_with_its_line(tmp_path):
    path = tmp_path / "q.csv"
    path.write_text('t,x\n0,1\n1,"2\n2,3\n')
    with pytest.raises(FileFormatError, match=r"q.csv, line 3: malformed CSV .*unterminated"):
        read_csv(path)


# ---------------------------------------------------------------------- model files


def _model_file(tmp_path, model=None):
    path = tmp_path / "m.json"
    save_model(model or DiscreteDMP(5).fit(reach()), path)
    return path


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda text: text.replace('"duration": 1.0', '"duration": 1' + "0" * 400),
         "duration is too large for a float"),
        (lambda text: text.replace('"n_basis": 5', '"n_basis": 1' + "0" * 30),
         "n_basis is out of range"),
        (lambda text: text.replace('"n_basis": 5', '"n_basis": 100000'),
         "n_basis must be at most"),
        (lambda text: "[" * 100000 + "]" * 100000, "nested too deeply"),
        (lambda text: text[:300], "not valid JSON"),
    ],
)
def test_malformed_model_files_raise_file_format_error(tmp_path, edit, fragment):
    path = _model_file(tmp_path)
    path.write_text(edit(path.read_text()))
    with pytest.raises(FileFormatError, match=fragment) as info:
        load_model(path)
    assert str(info.value).startswith(str(path))


def test_deeply_nested_plain_hyperparameter_is_refused(tmp_path):
    path = _model_file(tmp_path)
    data = json.loads(path.read_text())
    nested: list = []
    for _ in range(100):
        nested = [nested]
    data["hyperparameters"]["rfwr_params"] = {"a": nested}
    path.write_text(json.dumps(data))
    with pytest.raises(FileFormatError, match="nested more than"):
        load_model(path)


def test_model_widths_that_make_the_forcing_non_finite_are_named(tmp_path):
    model = DiscreteDMP(5).fit(reach())
    model.widths_ = np.full(5, 1e308)
    with pytest.raises(ValueError, match=r"forcing term is not finite: its kernels \(widths"):
        model.rollout()


# ---------------------------------------------------------------------- NPZ


def _npz(path, **arrays):
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    ("arrays", "fragment"),
    [
        ({"t": np.arange(4.0), "y": np.zeros((4, 0))}, "at least one column"),
        ({"t": np.arange(4.0), "y": np.zeros((4, 1)) + 1j}, "must hold real numbers"),
        ({"t": np.arange(4.0), "y": np.zeros((4, 1), bool)}, "must hold real numbers"),
        ({"t": np.arange(4.0), "y": np.zeros((4, 2)), "names": np.array(["a", "a"])},
         "names must be distinct"),
        ({"t": np.arange(4.0), "y": np.zeros((4, 2)), "names": np.array(["t", "a"])},
         "names must not be 't'"),
        ({"t": np.arange(4.0), "y": np.zeros((4, 2)), "names": np.array(["yd_a", "a"])},
         "names must not be 't' nor start with"),
        ({"t": np.arange(2.0), "y": np.zeros((2, 1))}, "at least 3 samples"),
        ({"t": np.array([0.0, 2.0, 1.0]), "y": np.zeros((3, 1))}, "strictly increasing"),
        ({"t": np.arange(3.0), "y": np.array([[0.0], [np.nan], [1.0]])}, "NaN or inf"),
    ],
)
def test_npz_reader_enforces_the_csv_rules(tmp_path, arrays, fragment):
    path = _npz(tmp_path / "x.npz", **arrays)
    with pytest.raises(FileFormatError, match=fragment) as info:
        read_npz(path)
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize("size", [0, 22, 300, 1000])
def test_truncated_npz_is_a_file_format_error(tmp_path, size):
    good = write_npz(tmp_path / "good.npz", reach())
    data = good.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[:size])
    with pytest.raises(FileFormatError, match=r"cut\.npz: "):
        read_npz(cut)


def test_npz_with_a_corrupt_member_is_a_file_format_error(tmp_path):
    good = write_npz(tmp_path / "good.npz", reach())
    raw = bytearray(good.read_bytes())
    with zipfile.ZipFile(good) as zf:
        info = zf.getinfo("y.npy")
    start = info.header_offset + 30 + len(info.filename) + 200
    raw[start : start + 50] = b"\xff" * 50
    bad = tmp_path / "bad.npz"
    bad.write_bytes(bytes(raw))
    with pytest.raises(FileFormatError, match=r"bad\.npz"):
        read_npz(bad)


# ---------------------------------------------------------------------- fuzzing


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.binary(max_size=400))
def test_random_bytes_never_escape_as_anything_but_file_format_error(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("fuzz")
    for name, reader in (("f.csv", read_csv), ("f.npz", read_npz), ("f.json", load_model)):
        path = folder / name
        path.write_bytes(data)
        try:
            reader(path)
        except FileFormatError as exc:
            assert str(exc).startswith(str(path)) and "\n" not in str(exc)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    cells=st.lists(
        st.lists(st.sampled_from(["0", "1", "2.5", "-1e3", "nan", "inf", "x", "", '"', "1e999",
                                  " 3", "#", "1_0"]), min_size=1, max_size=4),
        max_size=8,
    ),
    header=st.sampled_from(["t,x", "t,x,yd_x", "x,t", "t,t", "t,", "\ufefft,x", "t,x,y"]),
)
def test_random_csv_text_is_read_exactly_or_refused_with_a_line(tmp_path_factory, cells, header):
    path = tmp_path_factory.mktemp("csv") / "f.csv"
    path.write_text(header + "\n" + "".join(",".join(row) + "\n" for row in cells))
    try:
        traj = read_csv(path)
    except FileFormatError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)
        return
    assert np.all(np.isfinite(traj.y)) and np.all(np.diff(traj.t) > 0) and traj.n_samples >= 3


def test_rhythmic_model_files_round_trip(tmp_path):
    t = np.arange(0.0, 4.0, 0.002)
    model = RhythmicDMP().fit(t, np.sin(2 * np.pi * t / 0.8))
    path = _model_file(tmp_path, model)
    back = load_model(path)
    assert back.rollout() == model.rollout()
