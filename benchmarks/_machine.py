"""The machine line every benchmark prints."""

from __future__ import annotations

import os
import platform
import subprocess


def cpu_description() -> str:
    """CPU model (from ``lscpu``) and logical core count."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        name = next(
            line.split(":", 1)[1].strip()
            for line in out.splitlines()
            if line.startswith("Model name")
        )
    except (OSError, subprocess.CalledProcessError, StopIteration):
        name = platform.processor() or "unknown CPU"
    return f"{name}, {os.cpu_count()} logical cores"
