"""``reports/index.html``: the figures and the fitted numbers, one self-contained page."""

from __future__ import annotations

import html
from dataclasses import dataclass, field

import pandas as pd

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; color: #222;
       line-height: 1.45; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
figure { margin: 1em 0 2em; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: .92em; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #f3f3f3; } td.text, th.text { text-align: left; }
.note { color: #8a4b00; background: #fff6e5; padding: .4em .8em; border-left: 3px solid #e0a030; }
"""


@dataclass
class Section:
    """One section of the page: text, figures (path relative to the page) and tables."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)  # (src, caption)
    tables: list[tuple[str, pd.DataFrame]] = field(default_factory=list)  # (caption, frame)
    notes: list[str] = field(default_factory=list)  # what is missing and why


def table_html(frame: pd.DataFrame, digits: int = 3) -> str:
    """An HTML table of a frame; numbers right-aligned with ``digits`` significant digits."""
    head = "".join(
        f'<th class="{"num" if pd.api.types.is_numeric_dtype(frame[c]) else "text"}">'
        f"{html.escape(str(c))}</th>" for c in frame.columns)
    rows = []
    for _, row in frame.iterrows():
        cells = []
        for c in frame.columns:
            value = row[c]
            if isinstance(value, float):
                text, cls = ("–" if pd.isna(value) else f"{value:.{digits}g}"), "num"
            elif isinstance(value, int | bool):
                text, cls = str(value), "num"
            else:
                text, cls = ("–" if value is None else str(value)), "text"
            cells.append(f'<td class="{cls}">{html.escape(text)}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def render_index(title: str, intro: list[str], sections: list[Section]) -> str:
    """The page as a string (UTF-8 HTML5)."""
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    parts += [f"<p>{html.escape(p)}</p>" for p in intro]
    toc = "".join(f'<li><a href="#s{i}">{html.escape(s.title)}</a></li>'
                  for i, s in enumerate(sections))
    parts.append(f"<ol>{toc}</ol>")
    for i, s in enumerate(sections):
        parts.append(f'<h2 id="s{i}">{html.escape(s.title)}</h2>')
        parts += [f"<p>{html.escape(p)}</p>" for p in s.paragraphs]
        parts += [f'<p class="note">{html.escape(n)}</p>' for n in s.notes]
        for caption, frame in s.tables:
            parts.append(f"<p><b>{html.escape(caption)}</b></p>{table_html(frame)}")
        for src, caption in s.figures:
            parts.append(f'<figure><img src="{html.escape(src)}" alt="{html.escape(caption)}">'
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append("</body></html>\n")
    return "\n".join(parts)
