"""The shape every experiment of ``dmpkit reproduce`` shares: a task object and its findings.

An experiment is a small object in the manner of dm_control's tasks: it is configured in its
constructor (plain, validated parameters, no work), :meth:`Experiment.run` performs it and returns
an :class:`ExperimentReport`, and the report carries everything a reader needs: what the paper,
Schaal (2006) [1]_, claims beside what was measured (:class:`Claim`), figures and videos written
into the output folder, and every number as JSON-serialisable data for ``results.json``.

Experiments are usable from Python without the command line::

    from dmpkit.experiments.registry import make_experiment
    report = make_experiment("coupling", quick=True).run("out")
    print(report.claims[0].measured)

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

ProgressCallback = Callable[[str], None]
"""Called with a short note each time an experiment begins a new stage of its work."""


@dataclass(frozen=True)
class Claim:
    """One statement of the paper (Schaal 2006) set beside what the simulation shows.

    Attributes
    ----------
    statement : str
        What is claimed, in a sentence (e.g. "the arms drum in anti-phase").
    paper : str
        What the paper reports or predicts (a value, a range, or a qualitative statement).
    measured : str
        What this run measured, with its unit.
    holds : bool or None
        Whether the measurement supports the claim; ``None`` where the comparison is not a
        yes-or-no question (a figure to look at, a number the paper does not give).
    note : str
        Why it holds or not, or how the measurement was made, where that is not obvious.
    """

    statement: str
    paper: str
    measured: str
    holds: bool | None = None
    note: str = ""


@dataclass(frozen=True)
class Artifact:
    """A file an experiment wrote into the output folder: a figure (PNG) or a video (MP4/GIF)."""

    path: Path
    caption: str


@dataclass
class ExperimentReport:
    """What one experiment found: the report section and the numbers of ``results.json``.

    Attributes
    ----------
    name : str
        The experiment's name on the command line (``drumming``, ``bouncing``, ...).
    title : str
        Section title of the report.
    paper_section : str
        Where in the paper the experiment is described (e.g. "section 2.2, Fig. 2").
    summary_html : str
        A few paragraphs of trusted HTML: what was simulated and how, what came out.
    claims : list of Claim
        The paper's claims beside the measurements.
    figures, videos : list of Artifact
        Files written into the output folder.
    numbers : dict
        Every measured number, JSON-serialisable (see :func:`jsonable`).
    synthetic_data : str
        Empty, or a plain statement of which data were made for the experiment and how.
    wall_time : float
        Seconds the run took (filled by the caller when left at 0).
    settings : dict
        The experiment's declared settings with the values it ran with (filled by the caller;
        see :mod:`dmpkit.experiments.settings`).
    """

    name: str
    title: str
    paper_section: str
    summary_html: str
    claims: list[Claim] = field(default_factory=list)
    figures: list[Artifact] = field(default_factory=list)
    videos: list[Artifact] = field(default_factory=list)
    numbers: dict[str, Any] = field(default_factory=dict)
    synthetic_data: str = ""
    wall_time: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Return the report as plain JSON data (paths relative to the output folder's files)."""
        return {
            "name": self.name,
            "title": self.title,
            "paper_section": self.paper_section,
            "claims": [
                {
                    "statement": c.statement,
                    "paper": c.paper,
                    "measured": c.measured,
                    "holds": c.holds,
                    "note": c.note,
                }
                for c in self.claims
            ],
            "figures": [a.path.name for a in self.figures],
            "videos": [a.path.name for a in self.videos],
            "synthetic_data": self.synthetic_data,
            "wall_time_s": round(float(self.wall_time), 3),
            "settings": jsonable(self.settings),
            "numbers": jsonable(self.numbers),
        }


@runtime_checkable
class Experiment(Protocol):
    """A task of ``dmpkit reproduce``: configured at construction, performed by :meth:`run`."""

    name: str
    title: str

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Perform the experiment, write its figures and videos into ``out_dir``."""
        ...


def jsonable(value: Any) -> Any:
    """Convert numbers, arrays and nested containers to plain JSON data.

    numpy scalars become Python numbers, arrays become (nested) lists, tuples become lists,
    and non-finite floats become ``None`` (JSON has no NaN), so ``results.json`` is strict JSON.

    Raises
    ------
    TypeError
        For a value that has no JSON form (an object, a function).
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"numbers: {type(value).__name__} has no JSON form ({value!r:.60})")


def stage(progress: ProgressCallback | None, note: str) -> None:
    """Tell the progress callback (if any) that a new stage begins."""
    if progress is not None:
        progress(note)
