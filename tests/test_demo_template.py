"""The prose of the ``dmpkit demo`` report: a package file with a block for every part of the page,
shipped by the package data of pyproject.toml."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

import pytest

from dmpkit.interface import demo

ROOT = Path(__file__).resolve().parents[1]


def test_every_section_has_its_prose_and_every_placeholder_is_filled():
    blocks = demo.report_prose()
    for key, _ in demo.SECTIONS:
        assert key in blocks, f"no prose block for section {key}"
    values = {
        "n_shapes": 3, "n_demos": 21, "median_pct": "0.50", "worst_pct": "1.00",
        "worst_shape": "Angle", "final_speed_pct": "12", "shape": "GShape",
    }
    for key, block in blocks.items():
        text = block.substitute(values)
        assert "$" not in text, f"block {key} has an unfilled placeholder"
        assert text == text.strip() and text, f"block {key} is empty or not stripped"
    assert blocks["files"].substitute(values).count("models/GShape.json") == 3


def test_a_missing_value_is_an_error_not_a_literal_placeholder():
    with pytest.raises(KeyError, match="shape"):
        demo.report_prose()["closeup"].substitute({})


def test_the_template_is_package_data():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = config["tool"]["setuptools"]["package-data"]["dmpkit.interface"]
    assert any(fnmatch.fnmatch(demo.TEMPLATE, p) for p in patterns)
    assert (ROOT / "src" / "dmpkit" / "interface" / demo.TEMPLATE).is_file()


@pytest.mark.slow
def test_a_built_wheel_carries_the_template(tmp_path):
    """A non-editable install reads the prose from the wheel, so the wheel must hold it."""
    import subprocess
    import sys
    import zipfile

    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        check=True, capture_output=True, timeout=600,
    )
    (wheel,) = tmp_path.glob("dmpkit-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert f"dmpkit/interface/{demo.TEMPLATE}" in names
