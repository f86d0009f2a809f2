"""The machine line every benchmark prints."""

from __future__ import annotations

import os

from dmpkit.interface.reproduce import cpu_model


def cpu_description() -> str:
    """CPU model (the one the reproduce report names) and logical core count."""
    return f"{cpu_model()}, {os.cpu_count()} logical cores"
