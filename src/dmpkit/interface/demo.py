"""``dmpkit demo``: learn every LASA handwriting shape and write an HTML report.

Every shape is replayed in new situations.

The job, in order: fit one :class:`~dmpkit.DiscreteDMP` (library defaults, 50 kernels) to every
demonstration of every shape and replay it on the demonstration's time grid (the reproduction
error table); replay selected shapes to new goals, from new starts and with new durations; step
one shape online with the runner through a push in mid-movement and through a goal that jumps in
mid-movement; compare the formulations on a mirrored goal. Figures go into one
self-contained ``index.html`` (PNG embedded as base64); the fitted models (JSON) and the error
table (CSV) are written beside it.

This module runs the job and composes the page (:func:`run_demo`); the learning and the
scenarios are in :mod:`dmpkit.interface.demo_shapes`, the figures in
:mod:`dmpkit.interface.demo_figures` (their names are also importable from here), and the
page's prose in the package file ``templates/demo_report.html`` (:func:`report_prose`).
"""

from __future__ import annotations

import platform
import re
import time
from functools import cache
from importlib import resources
from pathlib import Path
from string import Template

import numpy as np

from dmpkit.data.io import atomic_write
from dmpkit.data.lasa import shape_names
from dmpkit.data.modelfile import save_model
from dmpkit.interface import figures as F
from dmpkit.interface.demo_figures import (
    fig_closeup,
    fig_durations,
    fig_formulations,
    fig_gallery,
    fig_goal_jump,
    fig_new_goals,
    fig_new_starts,
    fig_push,
)
from dmpkit.interface.demo_shapes import (
    HORIZON,
    N_BASIS,
    ShapeResult,
    learn_shape,
    relative_rms_error,
    replay_on_grid,
    run_goal_jump,
    run_push,
)
from dmpkit.interface.progress import Progress
from dmpkit.interface.report import Report

__all__ = [
    "FEATURED",
    "HORIZON",
    "N_BASIS",
    "QUICK_SHAPES",
    "SECTIONS",
    "TEMPLATE",
    "ShapeResult",
    "fig_closeup",
    "fig_durations",
    "fig_formulations",
    "fig_gallery",
    "fig_goal_jump",
    "fig_new_goals",
    "fig_new_starts",
    "fig_push",
    "learn_shape",
    "relative_rms_error",
    "replay_on_grid",
    "report_prose",
    "run_demo",
    "run_goal_jump",
    "run_push",
]

QUICK_SHAPES = ("GShape", "Snake", "Angle")
FEATURED = ("GShape", "Snake", "Angle", "Sshape", "WShape", "Leaf_2")
SECTIONS = (
    ("overview", "All shapes"),
    ("errors", "Reproduction errors"),
    ("closeup", "One shape up close"),
    ("goals", "New goals"),
    ("starts", "New starts"),
    ("durations", "New durations"),
    ("push", "Recovery from a push"),
    ("goal-jump", "A goal that jumps"),
    ("formulations", "The formulations"),
    ("files", "Files"),
)


# ---------------------------------------------------------------------- the job


def _pick(results: list[ShapeResult], wanted: tuple[str, ...], n: int) -> list[ShapeResult]:
    by_name = {r.name: r for r in results}
    picked = [by_name[w] for w in wanted if w in by_name]
    picked += [r for r in results if r not in picked]
    return picked[:n]


def run_demo(
    out_dir: str | Path = "dmpkit-report",
    *,
    quick: bool = False,
    shapes: list[str] | None = None,
    progress: bool = True,
) -> Path:
    """Run the demo and write the report; return the path of ``index.html``.

    Parameters
    ----------
    out_dir : path-like
        Folder for ``index.html``, ``errors.csv`` and ``models/`` (created if missing).
    quick : bool
        Only three shapes (every section is still written), for CI.
    shapes : list of str, optional
        The LASA shapes to learn (default: all 30, or three with ``quick``).
    progress : bool
        Show a progress bar on stderr.
    """
    started = time.perf_counter()
    if shapes is None:
        names = list(QUICK_SHAPES) if quick else shape_names()
    else:
        known = shape_names()
        unknown = [s for s in shapes if s not in known]
        if unknown:
            raise ValueError(f"shapes: unknown LASA shape(s) {unknown}; known: {', '.join(known)}")
        names = list(dict.fromkeys(shapes))
    out = Path(out_dir)
    (out / "models").mkdir(parents=True, exist_ok=True)
    n_figures = 8
    bar = Progress(len(names) + n_figures + 2, "dmpkit demo", enabled=progress)
    results = []
    for name in names:
        bar.step(f"learning {name}")
        results.append(learn_shape(name))
    featured = _pick(results, FEATURED, 3)
    main = featured[0]
    report = Report("dmpkit demo: the LASA handwriting set", SECTIONS)
    steps = (
        ("overview", lambda: fig_gallery(results), "gallery"),
        ("closeup", lambda: fig_closeup(main), "close-up"),
        ("goals", lambda: fig_new_goals(featured), "new goals"),
        ("starts", lambda: fig_new_starts(featured), "new starts"),
        ("durations", lambda: fig_durations(main), "new durations"),
        ("push", lambda: fig_push(main), "push"),
        ("goal-jump", lambda: fig_goal_jump(main), "goal jump"),
        ("formulations", lambda: fig_formulations(main), "formulations"),
    )
    images = {}
    for key, make, note in steps:
        bar.step(f"figure: {note}")
        images[key] = F.png_bytes(make(), dpi=90 if key == "overview" else 100)
    bar.step("saving models")
    for res in results:
        save_model(res.models[0], out / "models" / f"{res.name}.json")
    errors_csv = out / "errors.csv"
    rows = [
        f"{res.name},{k},{float(e)!r}\n" for res in results for k, e in enumerate(res.errors)
    ]
    atomic_write(errors_csv, "shape,demo,relative_rms_error\n" + "".join(rows))
    bar.step("writing report")
    wall = time.perf_counter() - started
    html = _compose(report, results, featured, images, wall, quick)
    index = out / "index.html"
    atomic_write(index, html)
    bar.finish(f"report: {index}")
    return index


def _final_speed(results: list[ShapeResult]) -> float:
    """Mean over the recordings of the final speed relative to the peak speed."""
    ratios = [
        np.linalg.norm(d.yd[-2]) / np.max(np.linalg.norm(d.yd, axis=1))
        for r in results
        for d in r.demos
    ]
    return float(np.mean(ratios))


#: The report's prose: a file of the package ``dmpkit.interface``, read with importlib.resources.
TEMPLATE = "templates/demo_report.html"
_BLOCK = re.compile(r"^<!-- block: ([\w-]+) -->$", re.MULTILINE)


@cache
def report_prose(name: str = TEMPLATE) -> dict[str, Template]:
    """Return the blocks of the report's prose, by name.

    Parameters
    ----------
    name : str
        Path of the template file inside the package ``dmpkit.interface``.

    Returns
    -------
    dict of str to string.Template
        Every block of the file (from a line ``<!-- block: NAME -->`` to the next), its text
        stripped, with ``$name`` placeholders for the figures the report fills in.
    """
    text = resources.files("dmpkit.interface").joinpath(name).read_text(encoding="utf-8")
    parts = _BLOCK.split(text)
    return {parts[i]: Template(parts[i + 1].strip()) for i in range(1, len(parts), 2)}


def _prose(key: str, **values) -> str:
    return report_prose()[key].substitute({k: str(v) for k, v in values.items()})


def _compose(report: Report, results, featured, images, wall: float, quick: bool) -> str:
    import matplotlib
    import scipy

    from dmpkit._version import __version__

    main = featured[0]
    all_errors = np.concatenate([r.errors for r in results])
    worst_shape = max(results, key=lambda r: r.errors.max())
    n_demos = all_errors.size
    median_pct, worst_pct = f"{100 * np.median(all_errors):.2f}", f"{100 * all_errors.max():.2f}"
    report.lead(
        _prose("lead", n_shapes=len(results), n_demos=n_demos, median_pct=median_pct,
               worst_pct=worst_pct, worst_shape=worst_shape.name)
        + (" " + _prose("quick") if quick else "")
    )
    report.facts(
        {
            "shapes": str(len(results)),
            "demonstrations": str(n_demos),
            "median error": f"{median_pct} %",
            "worst error": f"{worst_pct} %",
            "kernels per DOF": str(N_BASIS),
            "wall time": f"{wall:.1f} s",
        }
    )
    report.section(
        "overview",
        _prose("overview", final_speed_pct=f"{100 * _final_speed(results):.0f}"),
        images["overview"],
    )
    report.error_table("errors", _prose("errors"), [(r.name, r.errors) for r in results])
    for key in ("closeup", "goals", "starts", "durations", "push", "goal-jump", "formulations"):
        report.section(key, _prose(key, shape=main.name), images[key])
    report.section("files", _prose("files", shape=main.name))
    report.footer(
        f"dmpkit {__version__} · Python {platform.python_version()} · numpy "
        f"{np.__version__} · scipy {scipy.__version__} · matplotlib {matplotlib.__version__}"
        f" · {platform.machine()} · {wall:.1f} s · " + _prose("footer")
    )
    return report.html()
