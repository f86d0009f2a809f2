"""Trajectories on disk (CSV and NPZ), written atomically and read back exactly.

CSV layout (one header line, then one row per sample)::

    t,x,y,yd_x,yd_y,ydd_x,ydd_y
    0,0.5,1,0,0,0,0
    ...

The first column is the time ``t``; every other column is a position, named freely, unless its
name starts with ``yd_`` (velocity of the DOF named after the prefix) or ``ydd_`` (acceleration).
Velocities and accelerations are optional, but when given they are given for every DOF. Columns
may come in any order after ``t``. Lines that start with ``#`` are comments. Floats are written
as ``repr`` writes them, the shortest text that reads back to the same double, so a written
trajectory reads back exactly. Files are UTF-8, with or without the byte-order mark that
spreadsheets write. The header is the first line (plain CSV, which ``pandas.read_csv`` and
spreadsheets open with their defaults); files of earlier versions begin with the comment
``# dmpkit trajectory: N samples``, and where it is present the reader checks the count. A file
dmpkit writes is never cut short (:func:`atomic_write`).

NPZ files hold the arrays ``t`` (T,), ``y`` (T, D) and optionally ``yd``, ``ydd`` (T, D) and
``names`` (D,) (a string array); they are read without unpickling anything.

Differentiating noisy recordings is :func:`dmpkit.data.differentiation.differentiate`
(Savitzky-Golay for uniform sampling, a GCV smoothing spline otherwise);
:func:`~dmpkit.data.differentiation.with_derivatives` applies it to a trajectory read from disk;
resampling onto a new grid is :mod:`dmpkit.data.resampling`.

Every file dmpkit writes goes through :func:`atomic_write`: the new content is written to a
temporary file in the target's folder, flushed and synced to disk, and only then renamed over
the target, so a failed write (a full disk, a size limit, an interrupted process) leaves the
previous file byte for byte as it was.
"""

from __future__ import annotations

import csv
import io
import os
import re
import tempfile
import warnings
import zipfile
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from dmpkit._jit import USE_NUMBA
from dmpkit._validation import as_float_array
from dmpkit.data.trajectory import Trajectory
from dmpkit.numerics.floattext import format_rows

VELOCITY_PREFIX = "yd_"
ACCELERATION_PREFIX = "ydd_"
NPZ_KEYS = ("t", "y", "yd", "ydd", "names")
COUNT_COMMENT = "# dmpkit trajectory: {} samples"
_COUNT_PATTERN = re.compile(r"#\s*dmpkit trajectory:\s*(\d+)\s+samples\s*$")


class FileFormatError(ValueError):
    """A file that cannot be read as what it claims to be.

    The message names the file (and the line, where there is one) and the problem.
    """

    def __init__(self, path: str | os.PathLike, problem: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        self.problem = problem
        where = self.path if line is None else f"{self.path}, line {line}"
        super().__init__(f"{where}: {problem}")


class WriteError(OSError):
    """A file could not be written.

    The message names it and the reason, and says that the file previously at that path (if any)
    is unchanged.
    """

    def __init__(self, path: str | os.PathLike, reason: OSError) -> None:
        super().__init__(reason.errno, reason.strerror or str(reason), str(path))
        self.reason = reason

    def __str__(self) -> str:
        """Return the file name, the reason and that any earlier file there is unchanged."""
        why = self.strerror or type(self.reason).__name__
        return f"{self.filename}: not written ({why}); any file there before is unchanged"


def _new_file_mode() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


_DEFAULT_MODE = _new_file_mode()


def atomic_write(
    path: str | os.PathLike, content: bytes | str | Callable[[BinaryIO], object]
) -> Path:
    """Write a file so that it is either completely written or not changed at all.

    The content (bytes, a string written as UTF-8, or a function writing to a binary file
    object) goes to a temporary file in the target's folder, which is flushed, synced to disk
    (``os.fsync``) and renamed over the target (``os.replace``, atomic on POSIX and Windows).
    A failure at any point removes the temporary file and raises :class:`WriteError`, naming
    the file and the reason; the previous file at ``path``, if any, is left untouched. A new
    file gets the permissions ``open`` would give it; a replaced file keeps its own.

    Returns
    -------
    Path
    """
    path = Path(path)
    folder = path.parent
    try:
        mode = path.stat().st_mode & 0o7777 if path.exists() else _DEFAULT_MODE
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
    except OSError as exc:
        raise WriteError(path, exc) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            if callable(content):
                content(fh)
            else:
                fh.write(content.encode("utf-8") if isinstance(content, str) else content)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise WriteError(path, exc) from None
        raise
    _sync_folder(folder)
    return path


def _sync_folder(folder: Path) -> None:
    """Make the rename durable (POSIX); a no-op where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike) -> str:
    """Return a text file's content as UTF-8, with or without a byte-order mark.

    Raises
    ------
    FileFormatError
        The file is not UTF-8; the message gives the first undecodable byte and its offset.
    """
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FileFormatError(
            path,
            f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start} cannot be "
            "decoded (save the file as UTF-8)",
        ) from None


def default_names(n_dof: int) -> list[str]:
    """DOF names used when none are given: ``y0, y1, ...``."""
    return [f"y{j}" for j in range(n_dof)]


def _check_names(names: Sequence[str] | None, n_dof: int) -> list[str]:
    if names is None:
        return default_names(n_dof)
    names = list(names)
    if len(names) != n_dof:
        raise ValueError(f"names must hold {n_dof} entries (one per DOF), got {len(names)}")
    for name in names:
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"names must be non-empty strings, got {name!r}")
        if name != name.strip() or any(c in name for c in ',"\n\r#'):
            raise ValueError(
                f"names must not contain commas, quotes, '#' or spaces at the ends, got {name!r}"
            )
        if name == "t" or name.startswith((VELOCITY_PREFIX, ACCELERATION_PREFIX)):
            raise ValueError(
                f"names must not be 't' nor start with {VELOCITY_PREFIX!r} or "
                f"{ACCELERATION_PREFIX!r}, got {name!r}"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"names must be distinct, got {names}")
    return names


# ---------------------------------------------------------------------- CSV


def write_csv(
    path: str | os.PathLike, trajectory: Trajectory, names: Sequence[str] | None = None
) -> Path:
    """Write ``trajectory`` to a CSV file (layout in the module docstring) and return its path.

    Parameters
    ----------
    path : path-like
    trajectory : Trajectory
    names : sequence of str, optional
        One name per DOF (default ``y0, y1, ...``); velocity and acceleration columns are
        ``yd_<name>`` and ``ydd_<name>``.
    """
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    names = _check_names(names, trajectory.n_dof)
    header = ["t", *names]
    blocks = [trajectory.t[:, None], trajectory.y]
    if trajectory.yd is not None:
        header += [VELOCITY_PREFIX + n for n in names]
        blocks.append(trajectory.yd)
    if trajectory.ydd is not None:
        header += [ACCELERATION_PREFIX + n for n in names]
        blocks.append(trajectory.ydd)
    table = np.hstack(blocks)

    def write(fh: BinaryIO) -> None:
        fh.write((",".join(header) + "\n").encode())
        for k in range(0, len(table), WRITE_ROWS):
            fh.write(_csv_lines(table[k : k + WRITE_ROWS]))

    return atomic_write(path, write)


WRITE_ROWS = 65536
"""Rows formatted at a time by :func:`write_csv` (about 6 MB of text for 4 columns)."""


def _csv_lines(rows: np.ndarray) -> bytes:
    """Return CSV lines of ``repr`` texts: compiled where numba is, else by ``repr`` itself."""
    if USE_NUMBA and np.all(np.isfinite(rows)):
        return format_rows(rows)
    return "".join(",".join(map(repr, row)) + "\n" for row in rows.tolist()).encode()


def derivative_columns(labels: Sequence[str], names: Sequence[str]) -> dict[str, list[str]]:
    """Return the velocity and acceleration columns of a table, in the order of its DOF.

    ``labels`` are a table's column names (CSV header or DataFrame), ``names`` its position
    columns. A table gives ``yd_<name>`` (``ydd_<name>``) columns for every DOF or for none;
    the result holds ``"yd"`` and ``"ydd"`` only where they are given.

    Raises
    ------
    ValueError
        A derivative column names no position column, or is given for some DOF only.
    """
    groups = {}
    for key, prefix in (("ydd", ACCELERATION_PREFIX), ("yd", VELOCITY_PREFIX)):
        cols = [c for c in labels if c.startswith(prefix)]
        if key == "yd":
            cols = [c for c in cols if not c.startswith(ACCELERATION_PREFIX)]
        if not cols:
            continue
        unknown = [c for c in cols if c[len(prefix) :] not in names]
        if unknown:
            raise ValueError(
                f"column {unknown[0]!r} names no position column (positions: {', '.join(names)})"
            )
        missing = [prefix + n for n in names if prefix + n not in cols]
        if missing:
            raise ValueError(
                f"{'velocity' if key == 'yd' else 'acceleration'} columns must be given "
                f"for every DOF; missing {', '.join(missing)}"
            )
        groups[key] = [prefix + n for n in names]
    return groups


def _parse_header(cells: list[str], path, line: int) -> tuple[list[str], dict[str, list[int]]]:
    """Position names and the column indices of the ``y``, ``yd``, ``ydd`` groups."""
    cells = [c.strip() for c in cells]
    if all(_is_number(c) for c in cells):
        raise FileFormatError(
            path, "missing header: expected a first line like 't,y0,y1' naming the columns", line
        )
    if cells[0] != "t":
        raise FileFormatError(path, f"the first column must be 't' (time), got {cells[0]!r}", line)
    if len(cells) < 2:
        raise FileFormatError(path, "no position columns after 't'", line)
    seen: dict[str, int] = {}
    for k, name in enumerate(cells):
        if not name:
            raise FileFormatError(path, f"column {k + 1} has an empty name", line)
        if name in seen:
            raise FileFormatError(
                path,
                f"column name {name!r} appears twice (columns {seen[name] + 1} and {k + 1})",
                line,
            )
        seen[name] = k
    names = [c for c in cells[1:] if not c.startswith((VELOCITY_PREFIX, ACCELERATION_PREFIX))]
    if not names:
        raise FileFormatError(path, "no position columns after 't'", line)
    try:
        derivatives = derivative_columns(cells[1:], names)
    except ValueError as exc:
        raise FileFormatError(path, str(exc), line) from None
    groups = {"y": [seen[n] for n in names]}
    groups.update({key: [seen[c] for c in cols] for key, cols in derivatives.items()})
    return names, groups


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_csv(
    path: str | os.PathLike, *, return_names: bool = False
) -> Trajectory | tuple[Trajectory, list[str]]:
    """Read a trajectory written by :func:`write_csv` (or by hand, same layout).

    Parameters
    ----------
    path : path-like
    return_names : bool
        Also return the DOF names from the header.

    Raises
    ------
    FileFormatError
        On a file that is not UTF-8, an empty file, a missing or inconsistent header, ragged
        rows, an unterminated quote, non-numeric or non-finite cells, time that does not strictly
        increase, fewer than 3 samples, or fewer samples than its first line announces; the
        message names the file, the line and the problem.

    Notes
    -----
    The numbers are parsed in one vectorised pass (``numpy.loadtxt``); only a file that fails a
    check is parsed again row by row, to name the line at fault.
    """
    path = Path(path)
    header_line, header, announced = _find_header(path)
    names, groups = _parse_header(header, path, header_line)
    data = _read_rows(path, header_line, header)
    t = data[:, 0]
    if t.size < 3:
        raise FileFormatError(path, f"at least 3 samples are needed, got {t.size}")
    if announced is not None and announced != t.size:
        raise FileFormatError(
            path,
            f"the file holds {t.size} samples where its first line announces {announced}: it "
            "was cut short or edited (an interrupted copy or write?)",
        )
    traj = Trajectory._from_checked(
        t,
        data[:, groups["y"]],
        data[:, groups["yd"]] if "yd" in groups else None,
        data[:, groups["ydd"]] if "ydd" in groups else None,
    )
    return (traj, names) if return_names else traj


def _csv_cells(line: str, path, number: int) -> list[str]:
    """One line's cells; quotes must close on the line they open."""
    try:
        return next(csv.reader([line], strict=True), [])
    except csv.Error as exc:
        raise FileFormatError(path, f"malformed CSV ({exc}; unterminated quote?)", number) from None


def _skipped(line: str) -> bool:
    stripped = line.strip()
    return not stripped or stripped.startswith("#")


def _find_header(path: Path) -> tuple[int, list[str], int | None]:
    """Line number and cells of the header, and the sample count announced before it."""
    announced = None
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            for number, line in enumerate(fh, start=1):
                if _skipped(line):
                    match = _COUNT_PATTERN.match(line.strip())
                    if match:
                        announced = int(match.group(1))
                    continue
                return number, _csv_cells(line.rstrip("\r\n"), path, number), announced
    except UnicodeDecodeError:
        read_text(path)  # raises the FileFormatError that names the byte
        raise
    raise FileFormatError(path, "the file is empty (no header and no data)")


READ_BYTES = 1 << 22
"""The reader parses a file in blocks of about this many bytes (whole lines)."""
CHECK_LINES = 4096
"""A block that fails a check is parsed again in pieces of this many lines, and only the
piece at fault row by row (to name its line): a bad cell costs the same time as a good one."""


def _read_rows(path: Path, header_line: int, header: list[str]) -> np.ndarray:
    """Return the numeric table after the header, parsed block by block (bounded memory).

    Each block of about :data:`READ_BYTES` is parsed in one vectorised pass
    (``numpy.loadtxt``) and checked (width, finite, increasing time); a block that fails is
    parsed again in pieces of :data:`CHECK_LINES` lines, and the piece at fault row by row,
    which raises naming the line.
    """
    parts: list[np.ndarray] = []
    last = -np.inf
    with open(path, "rb") as fh:
        for _ in range(header_line):
            fh.readline()
        number = header_line  # lines before the block
        offset = fh.tell()
        while True:
            block = fh.read(READ_BYTES)
            if not block:
                break
            if not block.endswith(b"\n"):
                block += fh.readline()
            try:
                text = block.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise FileFormatError(
                    path,
                    f"not UTF-8 text: byte 0x{block[exc.start]:02x} at offset "
                    f"{offset + exc.start} cannot be decoded (save the file as UTF-8)",
                ) from None
            data = _parsed(text, len(header), last)
            if data is None:
                data = _checked_block(text.split("\n"), path, number, header, last)
            if data.shape[0]:
                parts.append(data)
                last = data[-1, 0]
            number += block.count(b"\n")
            offset += len(block)
    if not parts:
        raise FileFormatError(path, "the header is followed by no data rows", header_line)
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _parsed(text, width: int, last: float) -> np.ndarray | None:
    """Return the rows of ``text`` (a string or list of lines) in one pass, ``None`` if bad."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            data = np.loadtxt(
                io.StringIO(text) if isinstance(text, str) else text,
                delimiter=",", comments="#", ndmin=2,
            )
    except ValueError:
        return None
    if data.shape[0] == 0:
        return np.empty((0, width))
    if data.shape[1] != width or not np.all(np.isfinite(data)):
        return None
    t = data[:, 0]
    if not t[0] > last or np.any(np.diff(t) <= 0):
        return None
    return data


def _checked_block(lines: list[str], path, number: int, header: list[str], last: float):
    """Parse a failed block's ``lines`` (the first is line ``number + 1``) piece by piece."""
    parts = []
    for k in range(0, len(lines), CHECK_LINES):
        piece = lines[k : k + CHECK_LINES]
        data = _parsed(piece, len(header), last)
        if data is None:
            data = _checked_rows(piece, path, number + k, header, last)
        if data.shape[0]:
            parts.append(data)
            last = data[-1, 0]
    return np.concatenate(parts) if parts else np.empty((0, len(header)))


def _cell_value(cell: str) -> float | None:
    """Return a cell's number, or ``None`` for text that is not a plain decimal number.

    Python's ``float`` also takes digit-group underscores (``1_0`` is 10) and non-ASCII digits;
    a CSV cell may not.
    """
    if "_" in cell or not cell.isascii():
        return None
    try:
        return float(cell)
    except ValueError:
        return None


def _checked_rows(lines: list[str], path, number: int, header: list[str], last: float):
    """Parse ``lines`` (the first is line ``number + 1``) one by one, raising at a bad line."""
    width = len(header)
    rows: list[list[float]] = []
    for at, line in enumerate(lines, start=number + 1):
        line = line.rstrip("\r")
        if _skipped(line):
            continue
        cells = _csv_cells(line, path, at)
        if len(cells) != width:
            raise FileFormatError(
                path,
                f"ragged row: {len(cells)} cells where the header has {width} columns",
                at,
            )
        values = []
        for k, cell in enumerate(cells):
            value = _cell_value(cell)
            if value is None:
                raise FileFormatError(
                    path,
                    f"non-numeric cell {cell.strip()!r} in column {k + 1} "
                    f"({header[k].strip()!r})",
                    at,
                )
            if not np.isfinite(value):
                raise FileFormatError(
                    path,
                    f"non-finite value {cell.strip()!r} in column {k + 1} "
                    f"({header[k].strip()!r})",
                    at,
                )
            values.append(value)
        previous = rows[-1][0] if rows else last
        if not values[0] > previous:
            raise FileFormatError(
                path,
                f"time must strictly increase: t = {values[0]!r} follows t = {previous!r}",
                at,
            )
        rows.append(values)
    return np.array(rows, dtype=float) if rows else np.empty((0, width))


# ---------------------------------------------------------------------- NPZ


def write_npz(
    path: str | os.PathLike, trajectory: Trajectory, names: Sequence[str] | None = None
) -> Path:
    """Write ``trajectory`` to an uncompressed NPZ file.

    The arrays are ``t``, ``y`` (and ``yd``, ``ydd``, ``names`` where present). ``numpy.savez``
    appends ``.npz`` to a name without it.
    """
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    arrays = {"t": trajectory.t, "y": trajectory.y}
    if trajectory.yd is not None:
        arrays["yd"] = trajectory.yd
    if trajectory.ydd is not None:
        arrays["ydd"] = trajectory.ydd
    arrays["names"] = np.array(_check_names(names, trajectory.n_dof), dtype=str)
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    return atomic_write(path, lambda fh: np.savez(fh, **arrays))


def _check_npz_member(archive: np.lib.npyio.NpzFile, key: str, path: Path) -> None:
    """Refuse a member whose ``.npy`` header claims more data than the member holds.

    numpy allocates the array the header describes before reading it, so a 200 KB file whose
    header says ``(1e9, 2)`` would ask for 16 GB (a ``MemoryError``, or the process killed).
    The header's shape and dtype are read first and their size compared with the member's
    uncompressed size in the archive's directory.
    """
    name = key + ".npy"
    try:
        info = archive.zip.getinfo(name)
        with archive.zip.open(name) as member:
            version = np.lib.format.read_magic(member)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(member)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(member)
            else:
                return  # another version: numpy's own reader decides
            header = member.tell()
    except (ValueError, KeyError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as exc:
        raise FileFormatError(path, f"array {key!r}: a damaged header ({_one_line(exc)})") from None
    if dtype.hasobject:
        return  # refused by np.load without pickle, with its own message
    claimed = float(np.prod([float(n) for n in shape])) * dtype.itemsize
    held = info.file_size - header
    if claimed > held:
        raise FileFormatError(
            path,
            f"array {key!r}: its header claims shape {tuple(shape)} of {dtype} "
            f"({claimed:.3g} bytes), but the file holds {held} bytes of it (damaged or forged)",
        )


def read_npz(
    path: str | os.PathLike, *, return_names: bool = False
) -> Trajectory | tuple[Trajectory, list[str]]:
    """Read a trajectory written by :func:`write_npz`; pickled objects are refused.

    The rules are those of :func:`read_csv`: real numbers only (no complex, boolean or object
    arrays), every value finite, at least one DOF and three samples, strictly increasing time,
    and DOF names that are distinct, non-empty and neither ``t`` nor ``yd_``/``ydd_``-prefixed.

    Raises
    ------
    FileFormatError
        On a file that is not a readable NPZ archive (truncated, corrupt, a single ``.npy``),
        unexpected or missing arrays, or an array that breaks the rules above.
    """
    path = Path(path)
    try:
        archive = np.load(path, allow_pickle=False)
    except (ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise FileFormatError(path, f"not a readable NPZ file ({_one_line(exc)})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise FileFormatError(path, "not an NPZ archive (a single .npy array?)")
    with archive:
        keys = set(archive.files)
        extra = sorted(keys - set(NPZ_KEYS))
        if extra:
            raise FileFormatError(
                path, f"unexpected arrays {extra}; an NPZ trajectory holds {', '.join(NPZ_KEYS)}"
            )
        missing = [k for k in ("t", "y") if k not in keys]
        if missing:
            raise FileFormatError(path, f"missing arrays {missing}")
        for key in keys:
            _check_npz_member(archive, key, path)
        try:
            arrays = {k: archive[k] for k in keys}
        except ValueError as exc:
            raise FileFormatError(
                path, f"an array cannot be read without pickle ({_one_line(exc)})"
            ) from None
        except (EOFError, OSError, zipfile.BadZipFile, zlib.error) as exc:
            raise FileFormatError(path, f"a damaged array ({_one_line(exc)})") from None
    for key in ("t", "y", "yd", "ydd"):
        if key in arrays and arrays[key].dtype.kind not in "iuf":
            raise FileFormatError(
                path, f"{key!r} must hold real numbers, got dtype {arrays[key].dtype}"
            )
    try:
        fields = {
            k: as_float_array(arrays[k], k) if k in arrays else None
            for k in ("t", "y", "yd", "ydd")
        }
        traj = Trajectory(**fields)
    except (TypeError, ValueError) as exc:
        raise FileFormatError(path, str(exc)) from None
    names = default_names(traj.n_dof)
    if "names" in arrays:
        raw = arrays["names"]
        if raw.dtype.kind != "U" or raw.shape != (traj.n_dof,):
            raise FileFormatError(
                path, f"'names' must be {traj.n_dof} strings, got {raw.dtype} of shape {raw.shape}"
            )
        try:
            names = _check_names([str(n) for n in raw], traj.n_dof)
        except ValueError as exc:
            raise FileFormatError(path, str(exc)) from None
    return (traj, names) if return_names else traj


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


# ---------------------------------------------------------------------- by suffix


def read_trajectory(
    path: str | os.PathLike, *, return_names: bool = False
) -> Trajectory | tuple[Trajectory, list[str]]:
    """Read a ``.csv`` or ``.npz`` trajectory, chosen by the file's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        return read_npz(path, return_names=return_names)
    if suffix == ".csv":
        return read_csv(path, return_names=return_names)
    raise FileFormatError(path, f"unknown trajectory suffix {suffix!r}; use .csv or .npz")


def write_trajectory(
    path: str | os.PathLike, trajectory: Trajectory, names: Sequence[str] | None = None
) -> Path:
    """Write a ``.csv`` or ``.npz`` trajectory, chosen by the file's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        return write_npz(path, trajectory, names)
    if suffix == ".csv":
        return write_csv(path, trajectory, names)
    raise ValueError(f"path must end in .csv or .npz, got {str(path)!r}")


# ---------------------------------------------------------------------- processing
