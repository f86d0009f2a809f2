#!/usr/bin/env bash
# Set up everything the test suite needs on a fresh machine with only python3, then run it.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    if ! ldconfig -p | grep -q libEGL.so.1; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
            libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null
    fi
    # The C++ runner's comparison (tests/test_cpp_runner.py) builds cpp/ with CMake.
    if ! command -v cmake >/dev/null 2>&1 || ! command -v c++ >/dev/null 2>&1; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
            cmake g++ >/dev/null
    fi
fi
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e '.[test,docs]'
.venv/bin/python -m ruff check src tests examples benchmarks
MUJOCO_GL=egl .venv/bin/python -m pytest -q "$@"
# The same kernels as plain Python (what runs without numba): the files that exercise every
# compiled kernel, its callers and the compiled-versus-plain comparisons.
NUMBA_DISABLE_JIT=1 .venv/bin/python -m pytest -q -p no:cacheprovider \
    tests/test_kernels.py tests/test_rfwr.py tests/test_discrete.py tests/test_rhythmic.py \
    tests/test_superposition.py tests/test_cartesian.py tests/test_fit_linear.py \
    tests/test_fit_reuse.py tests/test_differentiation_speed.py tests/test_hold_kernel.py \
    tests/test_reliability_runners.py tests/test_reliability_inputs.py tests/test_core_items.py
# The API reference: every public name rendered from its docstring, warnings are errors.
MUJOCO_GL=egl .venv/bin/python -m sphinx -W --keep-going -q -b html -d docs/_build/doctrees \
    docs docs/_build/html
