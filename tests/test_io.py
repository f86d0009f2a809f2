"""Trajectory files (CSV, NPZ), their refusals, resampling and extension to rest."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dmpkit import Trajectory
from dmpkit.data.differentiation import differentiate, with_derivatives
from dmpkit.data.io import (
    FileFormatError,
    read_csv,
    read_npz,
    read_trajectory,
    write_csv,
    write_npz,
    write_trajectory,
)
from dmpkit.data.resampling import extend_to_rest, resample

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def trajectories(draw):
    n = draw(st.integers(3, 12))
    d = draw(st.integers(1, 3))
    steps = draw(arrays(float, n - 1, elements=st.floats(1e-6, 1e3)))
    t = draw(finite.filter(lambda x: abs(x) < 1e6)) + np.concatenate([[0.0], np.cumsum(steps)])
    if np.any(np.diff(t) <= 0):
        t = np.arange(n, dtype=float)
    y = draw(arrays(float, (n, d), elements=finite))
    yd = draw(st.none() | arrays(float, (n, d), elements=finite))
    ydd = draw(st.none() | arrays(float, (n, d), elements=finite))
    return Trajectory(t, y, yd, ydd)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(traj=trajectories())
def test_csv_round_trip_is_exact(tmp_path_factory, traj):
    path = tmp_path_factory.mktemp("csv") / "traj.csv"
    write_csv(path, traj)
    assert read_csv(path) == traj


@settings(max_examples=30, deadline=None)
@given(traj=trajectories())
def test_npz_round_trip_is_exact(tmp_path_factory, traj):
    path = tmp_path_factory.mktemp("npz") / "traj.npz"
    write_npz(path, traj)
    assert read_npz(path) == traj


def test_names_round_trip_and_column_order(tmp_path):
    t = np.linspace(0, 1, 5)
    traj = Trajectory(t, np.c_[t, 2 * t], np.c_[t * 0 + 1, t * 0 + 2])
    path = write_trajectory(tmp_path / "a.csv", traj, ["elbow", "wrist"])
    assert path.read_text().splitlines()[0] == "t,elbow,wrist,yd_elbow,yd_wrist"  # plain CSV
    back, names = read_trajectory(path, return_names=True)
    assert back == traj and names == ["elbow", "wrist"]
    back, names = read_trajectory(
        write_trajectory(tmp_path / "a.npz", traj, ["e", "w"]), return_names=True
    )
    assert back == traj and names == ["e", "w"]
    # Columns may come in any order after t.
    (tmp_path / "b.csv").write_text("t,yd_b,a,b,yd_a\n0,1,2,3,4\n1,5,6,7,8\n2,9,10,11,12\n")
    back, names = read_csv(tmp_path / "b.csv", return_names=True)
    assert names == ["a", "b"]
    np.testing.assert_array_equal(back.y, [[2, 3], [6, 7], [10, 11]])
    np.testing.assert_array_equal(back.yd, [[4, 1], [8, 5], [12, 9]])
    assert back.ydd is None


def test_comments_and_blank_lines_are_skipped(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("# recorded by hand\nt,x\n0,1\n\n1,2\n# pause\n2,3\n\n")
    np.testing.assert_array_equal(read_csv(path).y[:, 0], [1, 2, 3])


@pytest.mark.parametrize(
    ("text", "line", "problem"),
    [
        ("", None, "empty"),
        ("\n\n", None, "empty"),
        ("0,1\n1,2\n2,3\n", 1, "missing header"),
        ("time,x\n0,1\n1,2\n2,3\n", 1, "first column must be 't'"),
        ("t,x\n", 1, "no data rows"),
        ("t,x,y\n0,1,2\n1,2\n2,3,4\n", 3, "ragged row"),
        ("t,x\n0,1\n1,2,3\n2,3\n", 3, "ragged row"),
        ("t,x\n0,1\n1,abc\n2,3\n", 3, "non-numeric cell 'abc'"),
        ("t,x\n0,1\n1,\n2,3\n", 3, "non-numeric cell ''"),
        ("t,x\n0,1\n1,nan\n2,3\n", 3, "non-finite"),
        ("t,x\n0,1\n1,inf\n2,3\n", 3, "non-finite"),
        ("t,x\n0,1\n1,2\n1,3\n", 4, "strictly increase"),
        ("t,x\n0,1\n2,2\n1,3\n", 4, "strictly increase"),
        ("t,x\n0,1\n1,2\n", None, "at least 3 samples"),
        ("t,x,x\n0,1,1\n1,2,2\n2,3,3\n", 1, "appears twice"),
        ("t,x,y,yd_x\n0,1,1,0\n1,2,2,0\n2,3,3,0\n", 1, "missing yd_y"),
        ("t,x,yd_z\n0,1,0\n1,2,0\n2,3,0\n", 1, "'yd_z' names no position"),
        ("t,yd_x\n0,1\n1,2\n2,3\n", 1, "no position columns"),
        ("t\n0\n1\n2\n", 1, "no position columns"),
        ("t,,x\n0,1,1\n1,2,2\n2,3,3\n", 1, "empty name"),
        # Python's float() reads '1_0' as 10 and Arabic-Indic digits as numbers; a cell may not.
        ("t,x\n0,1\n1,1_0\n2,3\n", 3, "non-numeric cell '1_0' in column 2 ('x')"),
        ("t,x\n0,1\n1_000,2\n2000,3\n", 3, "non-numeric cell '1_000' in column 1 ('t')"),
        ("t,x\n0,1\n1,\u0661\n2,3\n", 3, "non-numeric cell"),
    ],
)
def test_malformed_csv_is_refused_with_file_line_and_problem(tmp_path, text, line, problem):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FileFormatError) as info:
        read_csv(path)
    message = str(info.value)
    assert str(path) in message
    assert problem in message
    if line is not None:
        assert f"line {line}:" in message
    assert info.value.line == line


def test_malformed_npz_is_refused(tmp_path):
    t = np.arange(4.0)
    np.savez(tmp_path / "extra.npz", t=t, y=t, q=t)
    np.savez(tmp_path / "missing.npz", t=t)
    np.savez(tmp_path / "obj.npz", t=t, y=np.array([{"a": 1}] * 4, dtype=object))
    np.savez(tmp_path / "decreasing.npz", t=t[::-1], y=t)
    np.savez(tmp_path / "names.npz", t=t, y=t, names=np.array(["a", "b"]))
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    expected = {
        "extra": "unexpected arrays ['q']",
        "missing": "missing arrays ['y']",
        "obj": "without pickle",
        "decreasing": "strictly increasing",
        "names": "'names' must be 1 strings",
        "junk": "not a readable NPZ",
    }
    for stem, problem in expected.items():
        path = tmp_path / f"{stem}.npz"
        with pytest.raises(FileFormatError) as info:
            read_npz(path)
        assert str(path) in str(info.value) and problem in str(info.value), str(info.value)


def test_bad_suffix_and_names_are_refused(tmp_path):
    traj = Trajectory(np.arange(3.0), np.arange(3.0))
    with pytest.raises(FileFormatError, match="unknown trajectory suffix"):
        read_trajectory(tmp_path / "a.txt")
    with pytest.raises(ValueError, match=r"path must end in \.csv or \.npz"):
        write_trajectory(tmp_path / "a.txt", traj)
    for names in (["a", "b"], ["t"], ["yd_a"], ["a,b"], [""]):
        with pytest.raises(ValueError, match="names"):
            write_csv(tmp_path / "a.csv", traj, names)


# ---------------------------------------------------------------------- resampling


def _polynomial(t, coef):
    p = np.polynomial.Polynomial(coef)
    return p(t), p.deriv(1)(t), p.deriv(2)(t)


@pytest.mark.parametrize(("fields", "degree"), [("y", 3), ("y,yd", 3), ("y,yd,ydd", 5)])
def test_resample_is_exact_for_polynomials_of_its_degree(fields, degree):
    rng = np.random.default_rng(degree)
    t = np.sort(rng.uniform(0, 2, 9))
    t[0], t[-1] = 0.0, 2.0
    coef = rng.normal(size=(degree + 1, 2))
    cols = [_polynomial(t, coef[:, j]) for j in range(2)]
    y, yd, ydd = (np.stack([c[k] for c in cols], axis=1) for k in range(3))
    traj = Trajectory(t, y, yd if "yd" in fields else None, ydd if "ydd" in fields else None)
    t_new = np.linspace(0, 2, 57)
    out = resample(traj, t_new)
    ref = [_polynomial(t_new, coef[:, j]) for j in range(2)]
    np.testing.assert_allclose(out.y, np.stack([r[0] for r in ref], 1), atol=1e-10)
    if "yd" in fields:
        np.testing.assert_allclose(out.yd, np.stack([r[1] for r in ref], 1), atol=1e-9)
    else:
        assert out.yd is None
    if "ydd" in fields:
        np.testing.assert_allclose(out.ydd, np.stack([r[2] for r in ref], 1), atol=1e-8)
    else:
        assert out.ydd is None


def test_resample_derivatives_are_those_of_the_resampled_curve():
    t = np.linspace(0, 3, 40)
    traj = Trajectory(t, np.c_[np.sin(2 * t)], np.c_[2 * np.cos(2 * t)], np.c_[-4 * np.sin(2 * t)])
    fine = np.linspace(0, 3, 30001)
    out = resample(traj, fine)
    np.testing.assert_allclose(
        np.gradient(out.y[:, 0], fine, edge_order=2), out.yd[:, 0], atol=1e-6
    )
    np.testing.assert_allclose(
        np.gradient(out.yd[:, 0], fine, edge_order=2), out.ydd[:, 0], atol=1e-4
    )
    # At the original samples the given values come back.
    at_knots = resample(traj, t)
    np.testing.assert_allclose(at_knots.y, traj.y, atol=1e-14)
    np.testing.assert_allclose(at_knots.yd, traj.yd, atol=1e-12)
    np.testing.assert_allclose(at_knots.ydd, traj.ydd, atol=1e-10)


def test_resample_refuses_extrapolation_and_bad_grids():
    traj = Trajectory(np.linspace(0, 1, 5), np.arange(5.0))
    with pytest.raises(ValueError, match="t_new must lie within"):
        resample(traj, np.linspace(0, 1.5, 5))
    with pytest.raises(ValueError, match="t_new must be strictly increasing"):
        resample(traj, np.array([0.0, 0.5, 0.5, 1.0]))
    with pytest.raises(TypeError, match="trajectory"):
        resample(np.arange(3.0), np.arange(3.0))


def test_extend_to_rest_joins_smoothly_and_stops_at_the_last_point():
    t = np.linspace(0, 1, 101)
    y = np.c_[t**2, np.sin(t)]
    traj = Trajectory(t, y, np.c_[2 * t, np.cos(t)], np.c_[2 + 0 * t, -np.sin(t)])
    out = extend_to_rest(traj, 3.0)
    assert out.n_samples == 401
    np.testing.assert_allclose(np.diff(out.t), 0.01, atol=1e-12)
    assert out.t[-1] == pytest.approx(4.0)
    assert out.y[: traj.n_samples].tolist() == traj.y.tolist()
    np.testing.assert_allclose(out.y[-1], traj.y[-1], atol=1e-12)
    np.testing.assert_allclose(out.yd[-1], 0.0, atol=1e-10)
    np.testing.assert_allclose(out.ydd[-1], 0.0, atol=1e-8)
    # Continuous position, velocity and acceleration at the joint (one step of 0.01 apart).
    k = traj.n_samples
    np.testing.assert_allclose(out.y[k], out.y[k - 1] + 0.01 * out.yd[k - 1], atol=1e-3)
    np.testing.assert_allclose(out.yd[k], out.yd[k - 1] + 0.01 * out.ydd[k - 1], atol=1e-2)
    assert np.all(np.abs(out.ydd[k] - out.ydd[k - 1]) < 0.2)


def test_with_derivatives_uses_the_library_differentiator():
    t = np.linspace(0, 1, 50)
    y = np.c_[np.sin(3 * t)]
    out = with_derivatives(Trajectory(t, y), "savgol")
    yd, ydd = differentiate(t, y, "savgol")
    assert np.array_equal(out.yd, yd) and np.array_equal(out.ydd, ydd)
    full = Trajectory(t, y, yd, ydd)
    assert with_derivatives(full) is full


# ---------------------------------------------------------------------- plain CSV, large files


def reach_trajectory(n: int = 1001) -> Trajectory:
    """A synthesised minimum-jerk reach of two DOF with its derivatives."""
    t = np.linspace(0.0, 1.0, n)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    ds = 30 * t**2 - 60 * t**3 + 30 * t**4
    dds = 60 * t - 180 * t**2 + 120 * t**3
    return Trajectory(t, np.c_[s, 0.5 - 0.3 * s], np.c_[ds, -0.3 * ds], np.c_[dds, -0.3 * dds])


def test_written_csv_opens_in_pandas_and_genfromtxt_with_their_defaults(tmp_path):
    pandas = pytest.importorskip("pandas")
    traj = reach_trajectory()
    path = write_csv(tmp_path / "reach.csv", traj, ["x", "z"])
    frame = pandas.read_csv(path)
    assert list(frame.columns) == ["t", "x", "z", "yd_x", "yd_z", "ydd_x", "ydd_z"]
    assert len(frame) == traj.n_samples
    # pandas 3 parses decimals exactly by default (pandas 2's default parser could be an ulp off).
    close = {"rtol": 0} if int(pandas.__version__.split(".")[0]) >= 3 else {"rtol": 1e-15}
    np.testing.assert_allclose(frame[["x", "z"]].to_numpy(), traj.y, **close)
    np.testing.assert_allclose(frame["ydd_z"].to_numpy(), traj.ydd[:, 1], **close)
    table = np.genfromtxt(path, delimiter=",", names=True)
    assert table.dtype.names == ("t", "x", "z", "yd_x", "yd_z", "ydd_x", "ydd_z")
    np.testing.assert_array_equal(table["t"], traj.t)
    np.testing.assert_array_equal(table["yd_x"], traj.yd[:, 0])
    # A frame written by pandas reads back in dmpkit.
    frame.to_csv(tmp_path / "pandas.csv", index=False)
    np.testing.assert_allclose(read_csv(tmp_path / "pandas.csv").y, traj.y, rtol=1e-15)


def test_a_file_with_the_old_count_line_still_reads(tmp_path):
    traj = reach_trajectory(50)
    path = write_csv(tmp_path / "new.csv", traj)
    old = tmp_path / "old.csv"
    old.write_text("# dmpkit trajectory: 50 samples\n" + path.read_text())
    assert read_csv(old) == traj
    old.write_text("# dmpkit trajectory: 51 samples\n" + path.read_text())
    with pytest.raises(FileFormatError, match="first line announces 51"):
        read_csv(old)


def test_written_text_is_reprs_and_reads_back_bit_for_bit(tmp_path):
    rng = np.random.default_rng(11)
    bits = rng.integers(0, 2**63 - 1, size=6000, dtype=np.int64).view(np.float64)
    values = np.concatenate([
        bits[np.isfinite(bits)][:4000],
        rng.standard_normal(1000) * np.exp(rng.uniform(-60, 60, 1000)),
        [0.0, -0.0, 0.1, 1e16, 1e15, 1e23, 1e24, 5e-324, 2.2250738585072014e-308,
         1.7976931348623157e308, 1e-4, 1e-5, 9007199254740993.0, 2.0**-1022, 1/3],
    ])
    n = values.size // 3
    y = values[: 3 * n].reshape(n, 3)
    traj = Trajectory(np.arange(n) * 0.001, y)
    path = write_csv(tmp_path / "values.csv", traj)
    lines = path.read_text().splitlines()[1:]
    expected = [",".join(map(repr, row)) for row in np.c_[traj.t, y].tolist()]
    assert lines == expected
    back = read_csv(path)
    np.testing.assert_array_equal(back.y.view(np.int64), y.view(np.int64))


def test_a_bad_cell_deep_in_a_large_file_names_its_line(tmp_path):
    n = 300_000  # several read blocks
    t = np.arange(n) * 1e-3
    traj = Trajectory(t, np.c_[np.sin(t), np.cos(t), t])
    path = write_csv(tmp_path / "big.csv", traj)
    assert read_csv(path) == traj
    text = path.read_text().splitlines(keepends=True)
    for line, bad, problem in (
        (n + 1, "1_0", "non-numeric cell '1_0' in column 3"),
        (n // 2, "abc", "non-numeric cell 'abc' in column 3"),
        (n - 7, "nan", "non-finite value 'nan' in column 3"),
    ):
        cells = text[line - 1].rstrip("\n").split(",")
        cells[2] = bad
        changed = [*text[: line - 1], ",".join(cells) + "\n", *text[line:]]
        path.write_text("".join(changed))
        with pytest.raises(FileFormatError, match=rf"big\.csv, line {line}: {problem}"):
            read_csv(path)
    # Time that steps back across a block boundary is named at its line too.
    cells = text[n].split(",")
    cells[0] = "0.5"
    path.write_text("".join([*text[:n], ",".join(cells)]))
    with pytest.raises(FileFormatError, match=rf"line {n + 1}: time must strictly increase"):
        read_csv(path)


def test_the_row_formatter_gives_reprs_compiled_or_not():
    # Run with and without NUMBA_DISABLE_JIT=1: the same source, compiled or as Python.
    from dmpkit.numerics.floattext import format_rows

    rng = np.random.default_rng(5)
    bits = rng.integers(0, 2**63 - 1, size=900, dtype=np.int64).view(np.float64)
    values = np.concatenate([bits[np.isfinite(bits)][:600], rng.standard_normal(297),
                             [1e23, 5e-324, -0.0]])
    table = values[: values.size // 3 * 3].reshape(-1, 3)
    expected = "".join(",".join(map(repr, row)) + "\n" for row in table.tolist()).encode()
    assert format_rows(table) == expected
    with pytest.raises(ValueError, match="table"):
        format_rows(values)
