"""A tiny document model rendered twice: Markdown, and self-contained HTML (figures embedded).

Blocks are tuples: ("h1"|"h2"|"h3", text), ("p", text), ("ul", [items]),
("table", header, rows), ("img", filename, caption), ("html", fragment, text): raw HTML (an
interactive figure) in the HTML, ``text`` in its place in the Markdown. Text may use `code` spans and
**bold**.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

import numpy as np

__all__ = ["to_markdown", "to_html", "number_text", "settle_text"]


def to_markdown(blocks: list[tuple]) -> str:
    out: list[str] = []
    for b in blocks:
        kind = b[0]
        if kind in ("h1", "h2", "h3"):
            out.append("#" * int(kind[1]) + " " + b[1])
        elif kind == "p":
            out.append(b[1])
        elif kind == "ul":
            out.append("\n".join(f"- {x}" for x in b[1]))
        elif kind == "table":
            header, rows = b[1], b[2]
            out.append(
                "| "
                + " | ".join(header)
                + " |\n| "
                + " | ".join("---" for _ in header)
                + " |\n"
                + "\n".join("| " + " | ".join(str(c) for c in r) + " |" for r in rows)
            )
        elif kind == "img":
            out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
        elif kind == "html":
            out.append(b[2])
        else:
            raise ValueError(f"unknown block {kind!r}")
    return "\n\n".join(out) + "\n"


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", t)


_CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}
td,th{border:1px solid #bbb;padding:0.3em 0.6em;text-align:left;vertical-align:top}
th{background:#eee}img{max-width:100%;border:1px solid #ddd}figure{margin:1.5em 0}figcaption{font-style:italic;color:#555}
code{background:#f3f3f3;padding:0 0.2em}"""

# Sets data-images-loaded on <body> to "<loaded>/<total>" once the page has loaded, so a headless
# browser can check from the DOM that every embedded figure decoded.
_CHECK = """<script>window.addEventListener('load',function(){var i=document.images,n=0;
for(var k=0;k<i.length;k++){if(i[k].complete&&i[k].naturalWidth>0)n++;}
document.body.setAttribute('data-images-loaded',n+'/'+i.length);});</script>"""


def to_html(blocks: list[tuple], figure_dir: Path, title: str) -> str:
    """Self-contained HTML: every figure is embedded as a base64 data URI (PNG)."""
    out = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"
    ]
    for b in blocks:
        kind = b[0]
        if kind in ("h1", "h2", "h3"):
            out.append(f"<{kind}>{_inline(b[1])}</{kind}>")
        elif kind == "p":
            out.append(f"<p>{_inline(b[1])}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in b[1]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{_inline(h)}</th>" for h in b[1])
            body = "".join("<tr>" + "".join(f"<td>{_inline(str(c))}</td>" for c in r) + "</tr>" for r in b[2])
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        elif kind == "img":
            data = base64.b64encode((figure_dir / b[1]).read_bytes()).decode()
            out.append(
                f"<figure><img alt='{html.escape(b[2])}' src='data:image/png;base64,{data}'>"
                f"<figcaption>{_inline(b[2])}</figcaption></figure>"
            )
        elif kind == "html":
            out.append(f"<figure>{b[1]}</figure>")
        else:
            raise ValueError(f"unknown block {kind!r}")
    out.append(_CHECK + "</body></html>")
    return "\n".join(out)


def number_text(x, fmt: str = ".3g", unit: str = "") -> str:
    """A number as a cell of the report: ``x`` formatted with ``fmt`` and ``unit``; "never" for None (a
    time that was never reached), "inf" for a non-finite float."""
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "never" if x is None else "inf"
    return f"{x:{fmt}}{unit}"


def settle_text(x) -> str:
    """A settling time [s] as a cell of the report; "never" for None (not settled by the end)."""
    return "never" if x is None else f"{x:.3f} s"
