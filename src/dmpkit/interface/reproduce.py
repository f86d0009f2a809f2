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
from typing import Any

from dmpkit.data.io import atomic_write
from dmpkit.experiments.base import ExperimentReport
from dmpkit.experiments.registry import experiment_class, experiment_names, make_experiment
from dmpkit.experiments.settings import (
    parse_assignments,
    seeds_keyword,
    setting_names,
    split_assignment,
    used_settings,
)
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


def experiment_params(
    names: Sequence[str], assignments: Sequence[str] = (), seeds: int | None = None
) -> dict[str, dict[str, Any]]:
    """Return the constructor keywords of each experiment from ``--set`` texts and ``--seeds``.

    A ``NAME=VALUE`` applies to every selected experiment that declares ``NAME`` (see
    :mod:`dmpkit.experiments.settings`). ``seeds`` applies to every selected experiment that
    runs seeded trials; an experiment named on its own (not through ``all``) that runs none is
    refused.

    Parameters
    ----------
    names : sequence of str
        Experiment names or ``all``, as for :func:`run_reproduce`.
    assignments : sequence of str
        ``NAME=VALUE`` texts.
    seeds : int, optional
        Number of seeded trials (``--seeds``), at least 1.

    Raises
    ------
    ValueError
        For a name no selected experiment declares (the message lists the valid names), a bad
        value, a setting given twice, or ``seeds`` where it does not apply.
    """
    selected = resolve_names(list(names))
    everything = not names or "all" in names
    classes = {n: experiment_class(n) for n in selected}
    by_name: dict[str, list[str]] = {}
    for text in assignments:
        name, _ = split_assignment(text)
        by_name.setdefault(name, []).append(text)
    unknown = [n for n in by_name if not any(n in setting_names(c) for c in classes.values())]
    if unknown:
        valid = "; ".join(
            f"{n}: {', '.join(setting_names(c)) or 'none'}" for n, c in classes.items()
        )
        raise ValueError(
            f"--set: no selected experiment has a setting {', '.join(map(repr, unknown))}; "
            f"valid names: {valid}"
        )
    params = {
        n: parse_assignments(
            c, [t for name, texts in by_name.items() if name in setting_names(c) for t in texts]
        )
        for n, c in classes.items()
    }
    if seeds is not None:
        if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
            raise ValueError(f"--seeds must be a whole number >= 1, got {seeds!r}")
        seeded = [n for n, c in classes.items() if getattr(c, "seeds_setting", None)]
        if not everything or not seeded:
            takers = [n for n in experiment_names()
                      if getattr(experiment_class(n), "seeds_setting", None)]
            for c in classes.values():
                try:
                    seeds_keyword(c)
                except ValueError as exc:
                    raise ValueError(
                        f"{exc}; experiments that do: {', '.join(takers) or 'none'}"
                    ) from None
        for n in seeded:
            keyword = seeds_keyword(classes[n])
            if keyword in params[n]:
                raise ValueError(f"--seeds: {n} is given its number of seeds twice (--set)")
            params[n][keyword] = seeds
    return params


def run_reproduce(
    names: Sequence[str] = ("all",),
    out_dir: str | Path = "dmpkit-reproduce",
    *,
    quick: bool = False,
    progress: bool = True,
    assignments: Sequence[str] = (),
    seeds: int | None = None,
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
    assignments : sequence of str
        ``NAME=VALUE`` settings of the experiments (``--set``; see :func:`experiment_params`).
    seeds : int, optional
        Number of seeded trials of the experiments that run them (``--seeds``).
    """
    selected = resolve_names(list(names))
    params = experiment_params(names, assignments, seeds)
    # Every experiment is configured (and its settings checked) before the first one runs.
    experiments = {n: make_experiment(n, quick=quick, **params[n]) for n in selected}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    bar = Progress(len(selected) + 1, "dmpkit reproduce", enabled=progress)
    reports: list[ExperimentReport] = []
    for name in selected:
        experiment = experiments[name]
        bar.step(f"{name}")
        t0 = time.perf_counter()
        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
        report = experiment.run(folder, progress=lambda note, n=name: bar.note(f"{n}: {note}"))
        if not report.wall_time:
            report.wall_time = time.perf_counter() - t0
        report.settings = used_settings(experiment)
        reports.append(report)
    bar.step("writing report")
    wall = time.perf_counter() - started
    results = {
        "paper": "Schaal (2006), Dynamic movement primitives - a framework for motor control "
        "in humans and humanoid robotics",
        "quick": bool(quick),
        "set": list(assignments),
        "seeds": seeds,
        "wall_time_s": round(wall, 3),
        "machine": {"python": platform.python_version(), "cpu": cpu_model()},
        "experiments": {r.name: r.to_json() for r in reports},
    }
    atomic_write(out / "results.json", json.dumps(results, indent=1, allow_nan=False) + "\n")
    index = out / "index.html"
    atomic_write(index, compose(reports, out, wall, quick, list(assignments), seeds))
    bar.finish(f"report: {index}")
    return index


def compose(
    reports: Sequence[ExperimentReport],
    out: Path,
    wall: float,
    quick: bool,
    assignments: Sequence[str] = (),
    seeds: int | None = None,
) -> str:
    """Return the HTML page of the experiments' reports (figures embedded, videos linked).

    The header names the settings given on the command line (``--set``, ``--seeds``); each
    section lists every setting its experiment ran with.
    """
    given = [*assignments, *([f"seeds={seeds}"] if seeds is not None else [])]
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
            "settings": ", ".join(given) if given else "defaults",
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
    if report.settings:
        values = ", ".join(
            f"{k}={','.join(f'{x:g}' for x in v) if isinstance(v, list) else v}"
            for k, v in report.settings.items()
        )
        parts.append(f"<p><small>Settings: <code>{html.escape(values)}</code></small></p>")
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
