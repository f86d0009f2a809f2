"""``dmpkit reproduce``: run the experiments of Schaal (2006) and write one report.

The report (``index.html``) has one section per experiment: what Schaal (2006) claims beside what
the simulation measured, the prose of the experiment, its figures (embedded) and its videos
(files beside the page). ``results.json`` holds every number of every experiment.
"""

from __future__ import annotations

import base64
import html
import json
import platform
import time
from collections.abc import Sequence
from pathlib import Path

from dmpkit.data.io import atomic_write
from dmpkit.experiments.base import ExperimentReport
from dmpkit.experiments.registry import experiment_names, make_experiment
from dmpkit.interface.progress import Progress
from dmpkit.interface.report import Report

PAPER = (
    "S. Schaal, “Dynamic movement primitives – a framework for motor control in humans and "
    "humanoid robotics,” in <i>Adaptive Motion of Animals and Machines</i>, Springer, 2006, "
    "pp. 261–280"
)

CLAIMS_CSS = (
    "<style>td.holds{color:#188038;font-weight:600}td.fails{color:#d93025;font-weight:600}"
    "td.open{color:#5f6368}video,figure img.video{max-width:100%;border-radius:6px}"
    ".synthetic{background:#fef7e0;border-left:4px solid #f9ab00;padding:8px 12px;"
    "margin:12px 0;font-size:14px}figcaption{font-size:13px;color:#5f6368}</style>"
)


def resolve_names(names: Sequence[str]) -> list[str]:
    """Return the experiments to run: ``all`` (or nothing) means every one, in report order.

    Raises
    ------
    ValueError
        For a name that is not an experiment.
    """
    known = experiment_names()
    if not names or "all" in names:
        return list(known)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(
            f"experiments: unknown name(s) {', '.join(map(repr, unknown))}; "
            f"choose from {', '.join(known)} or all"
        )
    return [n for n in known if n in names]


def run_reproduce(
    names: Sequence[str] = ("all",),
    out_dir: str | Path = "dmpkit-reproduce",
    *,
    quick: bool = False,
    progress: bool = True,
) -> Path:
    """Run the experiments ``names`` and write the report; return the path of ``index.html``.

    Parameters
    ----------
    names : sequence of str
        Experiment names (see :func:`dmpkit.experiments.registry.experiment_names`) or ``all``.
    out_dir : path-like
        Folder for ``index.html``, ``results.json`` and the figures and videos (created).
    quick : bool
        The short version of every experiment (for CI): fewer trials, shorter runs.
    progress : bool
        Show a progress bar on stderr.
    """
    selected = resolve_names(list(names))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    bar = Progress(len(selected) + 1, "dmpkit reproduce", enabled=progress)
    reports: list[ExperimentReport] = []
    for name in selected:
        experiment = make_experiment(name, quick=quick)
        bar.step(f"{name}")
        t0 = time.perf_counter()
        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
        report = experiment.run(folder, progress=lambda note, n=name: bar.note(f"{n}: {note}"))
        if not report.wall_time:
            report.wall_time = time.perf_counter() - t0
        reports.append(report)
    bar.step("writing report")
    wall = time.perf_counter() - started
    results = {
        "paper": "Schaal (2006), Dynamic movement primitives - a framework for motor control "
        "in humans and humanoid robotics",
        "quick": bool(quick),
        "wall_time_s": round(wall, 3),
        "machine": {"python": platform.python_version(), "cpu": cpu_model()},
        "experiments": {r.name: r.to_json() for r in reports},
    }
    atomic_write(out / "results.json", json.dumps(results, indent=1, allow_nan=False) + "\n")
    index = out / "index.html"
    atomic_write(index, compose(reports, out, wall, quick))
    bar.finish(f"report: {index}")
    return index


def compose(reports: Sequence[ExperimentReport], out: Path, wall: float, quick: bool) -> str:
    """Return the HTML page of the experiments' reports (figures embedded, videos linked)."""
    page = Report(
        "dmpkit reproduce: the experiments of Schaal's movement-primitives paper",
        [(r.name, f"{r.title} ({r.paper_section})") for r in reports],
    )
    page.lead(
        f"Each section runs one experiment of {PAPER} in simulation (MuJoCo where there is a "
        "robot) and sets the paper's claims beside what the simulation measured. Where a claim "
        "does not come out, the table says so. Every number is also in "
        "<code>results.json</code>."
    )
    claims = [c for r in reports for c in r.claims]
    page.facts(
        {
            "experiments": str(len(reports)),
            "claims supported": f"{sum(c.holds is True for c in claims)} of "
            f"{sum(c.holds is not None for c in claims)}",
            "run time": f"{wall:.0f} s" + (" (quick)" if quick else ""),
        }
    )
    for r in reports:
        page.section(r.name, CLAIMS_CSS + section_html(r, out))
    page.footer(
        f"Written by dmpkit reproduce{' --quick' if quick else ''} in {wall:.0f} s on "
        f"{cpu_model()}, Python {platform.python_version()}."
    )
    return page.html()


def claims_table(report: ExperimentReport) -> str:
    """Return the claims of one experiment as an HTML table: paper, measured, verdict."""
    rows = ["<table><tr><th>claim</th><th>paper</th><th>measured</th><th></th></tr>"]
    for c in report.claims:
        verdict, cls = {True: ("holds", "holds"), False: ("does not hold", "fails")}.get(
            c.holds, ("see text", "open")
        )
        note = f"<br><small>{html.escape(c.note)}</small>" if c.note else ""
        rows.append(
            f"<tr><td>{html.escape(c.statement)}{note}</td><td>{html.escape(c.paper)}</td>"
            f"<td>{html.escape(c.measured)}</td><td class='{cls}'>{verdict}</td></tr>"
        )
    rows.append("</table>")
    return "".join(rows)


def section_html(report: ExperimentReport, out: Path) -> str:
    """One experiment's section: synthetic-data notice, prose, claims, figures, videos."""
    parts = []
    if report.synthetic_data:
        parts.append(
            f"<div class='synthetic'><b>Synthetic data.</b> {html.escape(report.synthetic_data)}"
            "</div>"
        )
    parts.append(report.summary_html)
    if report.claims:
        parts.append(claims_table(report))
    for fig in report.figures:
        data = base64.b64encode(Path(fig.path).read_bytes()).decode("ascii")
        caption = html.escape(fig.caption)
        parts.append(
            f'<figure><img alt="{caption}" src="data:image/png;base64,{data}">'
            f"<figcaption>{caption}</figcaption></figure>"
        )
    for video in report.videos:
        rel = html.escape(Path(video.path).resolve().relative_to(out.resolve()).as_posix())
        caption = html.escape(video.caption)
        if rel.endswith(".mp4"):
            media = f'<video controls loop muted src="{rel}"></video>'
        else:
            media = f'<img class="video" alt="{caption}" src="{rel}">'
        parts.append(f"<figure>{media}<figcaption>{caption}</figcaption></figure>")
    parts.append(
        f"<p><small>Run time {report.wall_time:.1f} s. Numbers: "
        f"<code>results.json</code> → <code>experiments.{html.escape(report.name)}</code>."
        "</small></p>"
    )
    return "".join(parts)


def cpu_model() -> str:
    """Return the CPU model from /proc/cpuinfo where there is one, else the platform's processor."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
