"""A self-contained HTML report: one file, figures embedded as base64 PNG, inline CSS."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence

import numpy as np

CSS = """
:root { --ink:#202124; --muted:#5f6368; --line:#e8eaed; --blue:#1a73e8; --bg:#f8f9fa; }
* { box-sizing: border-box; }
body { margin:0; font: 15px/1.55 -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial,
  sans-serif; color: var(--ink); background: var(--bg); }
header { background: linear-gradient(120deg, #174ea6, #1a73e8 60%, #4285f4); color: #fff;
  padding: 40px 24px 32px; }
header .wrap, main, footer .wrap { max-width: 1080px; margin: 0 auto; }
header h1 { margin: 0 0 8px; font-size: 30px; letter-spacing: -0.5px; }
header p { margin: 0; max-width: 820px; font-size: 16px; opacity: .95; }
header code { background: rgba(255,255,255,.18); color: #fff; }
nav { position: sticky; top: 0; z-index: 2; background: #fff; border-bottom: 1px solid
  var(--line); }
nav .wrap { max-width: 1080px; margin: 0 auto; padding: 8px 24px; display: flex; flex-wrap: wrap;
  gap: 4px 16px; font-size: 13px; }
nav a { color: var(--muted); text-decoration: none; }
nav a:hover { color: var(--blue); }
main { padding: 8px 24px 40px; }
.facts { display: grid; grid-template-columns: repeat(auto-fit, minmax(150px, 1fr)); gap: 12px;
  margin: 24px 0 8px; }
.fact { background: #fff; border: 1px solid var(--line); border-radius: 10px; padding: 12px 16px; }
.fact b { display: block; font-size: 22px; color: var(--blue); }
.fact span { font-size: 12px; color: var(--muted); text-transform: uppercase;
  letter-spacing: .5px; }
section { background: #fff; border: 1px solid var(--line); border-radius: 12px; padding: 8px 24px
  20px; margin: 20px 0; }
section h2 { font-size: 20px; margin: 16px 0 4px; }
section h2 .n { color: var(--blue); margin-right: 8px; }
figure { margin: 12px 0 0; }
figure img { width: 100%; height: auto; border-radius: 6px; }
code, pre { font: 13px/1.45 "SFMono-Regular", Menlo, Consolas, monospace; }
code { background: var(--bg); padding: 1px 4px; border-radius: 4px; }
pre { background: #202124; color: #e8eaed; padding: 12px 16px; border-radius: 8px;
  overflow-x: auto; }
table { border-collapse: collapse; width: 100%; font-size: 13px; margin-top: 8px; }
th, td { padding: 5px 10px; border-bottom: 1px solid var(--line); text-align: left; }
th { color: var(--muted); font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; width: 90px; white-space: nowrap; }
td.bar { width: 40%; }
.bar i { display: block; height: 10px; border-radius: 5px; background: var(--blue); }
.bar i.worst { background: #d93025; }
.cols { columns: 2 420px; column-gap: 32px; }
.cols table { break-inside: avoid; }
footer { color: var(--muted); font-size: 12px; padding: 0 24px 32px; }
"""


class Report:
    """Collects the parts of the report in order and renders one HTML page.

    ``sections`` is the ordered list of ``(anchor, title)``; each part is added by anchor.
    """

    def __init__(self, title: str, sections: Sequence[tuple[str, str]]) -> None:
        self.title = title
        self.titles = dict(sections)
        self.order = [key for key, _ in sections]
        self.parts: dict[str, str] = {}
        self._lead = ""
        self._facts = ""
        self._footer = ""

    def lead(self, text_html: str) -> None:
        """Set the paragraph under the title (trusted HTML)."""
        self._lead = text_html

    def facts(self, items: dict[str, str]) -> None:
        """Key figures shown as tiles."""
        tiles = "".join(
            f'<div class="fact"><b>{html.escape(v)}</b><span>{html.escape(k)}</span></div>'
            for k, v in items.items()
        )
        self._facts = f'<div class="facts">{tiles}</div>'

    def section(self, key: str, text_html: str, png: bytes | None = None) -> None:
        """Fill a section: explanatory HTML and optionally one figure."""
        body = text_html
        if png is not None:
            data = base64.b64encode(png).decode("ascii")
            alt = html.escape(self.titles[key])
            body += f'<figure><img alt="{alt}" src="data:image/png;base64,{data}"></figure>'
        self.parts[key] = body

    def error_table(self, key: str, text_html: str, rows: Sequence[tuple[str, np.ndarray]]) -> None:
        """Fill a section with the per-shape table of relative errors.

        Median and worst over the demos, and a bar.
        """
        top = max(float(np.max(e)) for _, e in rows)
        worst = max(rows, key=lambda r: float(np.max(r[1])))[0]
        half = (len(rows) + 1) // 2
        tables = []
        for chunk in (rows[:half], rows[half:]):
            if not chunk:
                continue
            lines = [
                "<table><tr><th>shape</th><th>demos</th><th>median</th><th>worst</th>"
                "<th>worst, to scale</th></tr>"
            ]
            for name, errors in chunk:
                cls = ' class="worst"' if name == worst else ""
                width = 100 * float(np.max(errors)) / top
                lines.append(
                    f'<tr><td>{html.escape(name)}</td><td class="num">{errors.size}</td>'
                    f'<td class="num">{100 * np.median(errors):.2f} %</td>'
                    f'<td class="num">{100 * np.max(errors):.2f} %</td>'
                    f'<td class="bar"><i{cls} style="width:{width:.1f}%"></i></td></tr>'
                )
            lines.append("</table>")
            tables.append("".join(lines))
        self.parts[key] = text_html + f'<div class="cols">{"".join(tables)}</div>'

    def footer(self, text: str) -> None:
        """Set the page's footer (plain text, escaped)."""
        self._footer = html.escape(text)

    def html(self) -> str:
        """Return the page. Every declared section must have been filled."""
        missing = [k for k in self.order if k not in self.parts]
        if missing:
            raise ValueError(f"report sections not filled: {missing}")
        nav = "".join(f'<a href="#{k}">{html.escape(self.titles[k])}</a>' for k in self.order)
        body = "".join(
            f'<section id="{k}"><h2><span class="n">{i}</span>{html.escape(self.titles[k])}'
            f"</h2>{self.parts[k]}</section>"
            for i, k in enumerate(self.order, start=1)
        )
        title = html.escape(self.title)
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{title}</title><style>{CSS}</style></head><body>"
            f'<header><div class="wrap"><h1>{title}</h1><p>{self._lead}</p></div></header>'
            f'<nav><div class="wrap">{nav}</div></nav>'
            f"<main>{self._facts}{body}</main>"
            f'<footer><div class="wrap">{self._footer}</div></footer></body></html>\n'
        )
