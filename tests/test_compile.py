"""No compilation inside a control tick, and no compiled files inside the package.

Each check runs in a fresh interpreter with an empty numba cache, the situation of a first run
on a new machine: the runners compile their step kernels in ``start()``, so the first ``step``
costs what every later one does (microseconds), not a compilation (seconds of CPU time).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dmpkit._jit import USE_NUMBA, cache_directory

SRC = Path(__file__).resolve().parents[1] / "src" / "dmpkit"

# Every test here runs fresh subprocesses (the quick subset, -m "not slow", skips them).
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not USE_NUMBA, reason="numba absent or disabled: nothing compiles"),
]

FIRST_STEPS = r"""
import json, time
import numpy as np
from dmpkit import DiscreteDMP, RhythmicDMP, StreamingDMP
from dmpkit.numerics.forcing import free_running_step, periodic_step
from dmpkit.learning.rfwr_kernels import _update_until_event

t = np.linspace(0.0, 1.0, 201)
y = np.column_stack([np.sin(np.pi * t) ** 2, t**3 * (10 - 15 * t + 6 * t**2)])
discrete = DiscreteDMP(20).fit(t, y)
t2 = np.linspace(0.0, 2.0, 401)
y2 = np.column_stack([np.sin(2 * np.pi * t2), np.cos(2 * np.pi * t2) ** 3])
rhythmic = RhythmicDMP(15).fit(t2, y2, period=1.0)
out = {}
for name, dmp in (("discrete", discrete), ("rhythmic", rhythmic)):
    t0 = time.perf_counter()
    runner = dmp.start()
    t1, c1 = time.perf_counter(), time.process_time()
    runner.step(1.0 / 420.0)
    c2, t2_ = time.process_time(), time.perf_counter()
    out[name] = {"start": t1 - t0, "first_step": c2 - c1, "first_step_wall": t2_ - t1}
    for _ in range(200):
        runner.step(1.0 / 420.0)
out["signatures"] = [len(k.signatures) for k in (free_running_step, periodic_step)]
stream = StreamingDMP(DiscreteDMP(20), 1.0, learner="rfwr", goal=y[-1])
compiled = len(_update_until_event.signatures)
t0 = time.process_time()
stream.update(0.0, y[0])
out["stream_first_update"] = time.process_time() - t0
out["stream_compiled_before"] = compiled
print(json.dumps(out))
"""


def _compiled_files(root: Path) -> list[Path]:
    return [*root.rglob("*.nbi"), *root.rglob("*.nbc")]


def _run(code: str, env_update: dict[str, str]) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(env_update)
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_first_step_after_start_is_not_a_compilation(tmp_path):
    cache = tmp_path / "numba-cache"
    before = set(_compiled_files(SRC))
    out = _run(FIRST_STEPS, {"NUMBA_CACHE_DIR": str(cache)})
    for name in ("discrete", "rhythmic"):
        # A compilation takes seconds of CPU; a step, microseconds (plus a one-off step matrix
        # for the new step length). CPU time of the process: on a busy machine the wall clock
        # also counts the time slices other processes took.
        assert out[name]["first_step"] < 5e-3, out
    # Stepping on compiled no second specialisation of either kernel.
    assert out["signatures"] == [1, 1]
    # The stream compiled its RFWR kernel when it was made, before the first sample.
    assert out["stream_compiled_before"] == 1
    assert out["stream_first_update"] < 5e-2, out
    # The cache went where it was told, and nothing was written into the package.
    assert _compiled_files(cache)
    assert set(_compiled_files(SRC)) == before


def test_cache_defaults_to_a_per_user_directory(tmp_path):
    out = _run(
        "import json; from dmpkit._jit import cache_directory; "
        "import dmpkit; from dmpkit import DiscreteDMP; import numpy as np; "
        "t = np.linspace(0, 1, 101); DiscreteDMP(10).fit(t, t**2).start().step(0.01); "
        "print(json.dumps({'dir': str(cache_directory())}))",
        {"XDG_CACHE_HOME": str(tmp_path / "xdg")},
    )
    expected = tmp_path / "xdg" / "dmpkit" / "numba"
    assert Path(out["dir"]) == expected
    assert _compiled_files(expected)
    assert not _compiled_files(SRC)


def test_cache_directory_respects_numba_cache_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_directory() == tmp_path / "mine"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache_directory() == Path.home() / ".cache" / "dmpkit" / "numba"


ANNOUNCED = r"""
import numpy as np
from dmpkit import DiscreteDMP
t = np.linspace(0.0, 1.0, 201)
DiscreteDMP(10).fit(t, np.column_stack([np.sin(t), t**2])).start().step(0.01)
print("{}")
"""


def test_the_first_compilation_is_announced_once(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")
    errors = []
    for _ in range(2):
        proc = subprocess.run([sys.executable, "-c", ANNOUNCED], env=env, capture_output=True,
                              text=True, timeout=600, check=False)
        assert proc.returncode == 0, proc.stderr
        errors.append(proc.stderr)
    # Compiled in the first process (said once), loaded from the cache in the second (silent).
    assert errors[0].count("compiling kernels, once") == 1, errors[0]
    assert "compiling kernels" not in errors[1], errors[1]


def test_import_dmpkit_loads_no_numerical_library():
    code = (
        "import sys, dmpkit; print(sorted(m for m in ('numpy', 'scipy', 'numba') if m in "
        "sys.modules)); dmpkit.DiscreteDMP; print('numpy' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout.split()
    assert out == ["[]", "True"]
