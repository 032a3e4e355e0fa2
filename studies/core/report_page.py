"""One self-contained HTML page per campaign report (report.html beside report.json).

A page is a title and a list of blocks, each a plain dict made by the helpers below: a heading,
a paragraph, commands, a table (a findings table marks each row agrees / disagrees / not
testable), a figure (the PNG embedded as base64, so the page is one file) and links to the runs'
folders. No framework: the standard library's html escaping and base64.

The page checks itself in the browser: a small script records every error event and, on load,
each figure's natural and drawn size into <pre id="selfcheck"> as JSON. A headless browser that
dumps the DOM (tests/test_report_page.py, with Debian's chromium) reads it back.
"""
from __future__ import annotations

import base64
import html
from pathlib import Path

from engine_ext.atomic_io import atomic_write_text

MARKS = {"agrees": "#1a7f37", "disagrees": "#b42318", "not testable": "#6e7781"}

_STYLE = """body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em;color:#1f2328;line-height:1.45}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}th,td{border:1px solid #d0d7de;padding:0.3em 0.6em;
vertical-align:top}th{background:#f6f8fa}pre{background:#f6f8fa;padding:0.6em;overflow-x:auto}
figure{margin:1.5em 0}figure img{max-width:100%;height:auto;border:1px solid #d0d7de}
figcaption{font-size:0.9em;color:#57606a}.mark{font-weight:bold;white-space:nowrap}#selfcheck{display:none}"""

# Records errors (capture phase: an image's failed load does not bubble) and, on load, the figures' sizes.
_SELF_CHECK = """window.__errors=[];window.addEventListener('error',function(e){var t=e.target;
window.__errors.push(t&&t.tagName?('load failed: '+t.tagName+' '+(t.alt||'')):String(e.message));},true);
window.addEventListener('load',function(){var f=[];for(var i=0;i<document.images.length;i++){var m=document.images[i];
f.push({alt:m.alt,natural_w:m.naturalWidth,natural_h:m.naturalHeight,w:m.clientWidth,h:m.clientHeight,
complete:m.complete});}document.getElementById('selfcheck').textContent=JSON.stringify({errors:window.__errors,
figures:f,title:document.title});});"""


def heading(text, level=2):
    return dict(kind="heading", text=text, level=level)


def para(text):
    return dict(kind="para", text=text)


def commands(*lines):
    return dict(kind="commands", lines=list(lines))


def table(columns, rows, mark_column=None):
    """rows: lists of cells; mark_column: the index of the agrees / disagrees / not testable cell."""
    if mark_column is not None:
        for r in rows:
            if r[mark_column] not in MARKS:
                raise ValueError(f"table: mark {r[mark_column]!r} is not one of {', '.join(MARKS)}")
    return dict(kind="table", columns=list(columns), rows=[list(r) for r in rows], mark_column=mark_column)


def md_table(lines, mark_column=None):
    """A table block from markdown table lines ("| a | b |"; the separator row is skipped), so a
    report's markdown tables feed its page without being written twice."""
    rows = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines if ln.strip().startswith("|")]
    rows = [r for r in rows if not all(set(c) <= set("-: ") for c in r)]
    if not rows:
        raise ValueError("md_table: no table lines")
    return table(rows[0], rows[1:], mark_column)


def figure(png_path, caption):
    return dict(kind="figure", path=str(png_path), caption=caption)


def links(items):
    """items: (text, href relative to the page)."""
    return dict(kind="links", items=list(items))


def _cell(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _block(b):
    e = html.escape
    k = b["kind"]
    if k == "heading":
        return f"<h{b['level']}>{e(b['text'])}</h{b['level']}>"
    if k == "para":
        return f"<p>{e(b['text'])}</p>"
    if k == "commands":
        return "<pre>" + "\n".join(e(x) for x in b["lines"]) + "</pre>"
    if k == "table":
        head = "".join(f"<th>{e(c)}</th>" for c in b["columns"])
        body = []
        for r in b["rows"]:
            cells = []
            for j, v in enumerate(r):
                if j == b["mark_column"]:
                    cells.append(f'<td class="mark" style="color:{MARKS[v]}">{e(v)}</td>')
                else:
                    cells.append(f"<td>{e(_cell(v))}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
    if k == "figure":
        p = Path(b["path"])
        data = base64.b64encode(p.read_bytes()).decode("ascii") if p.is_file() else ""
        return (f'<figure><img alt="{e(p.name)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{e(b['caption'])}</figcaption></figure>")
    if k == "links":
        return "<ul>" + "".join(f'<li><a href="{e(h)}">{e(t)}</a></li>' for t, h in b["items"]) + "</ul>"
    raise ValueError(f"block kind {k!r}: allowed heading, para, commands, table, figure, links")


def render(title, blocks):
    body = "\n".join(_block(b) for b in blocks)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{_STYLE}</style><script>{_SELF_CHECK}</script></head>\n<body><h1>{html.escape(title)}</h1>\n"
            f'{body}\n<pre id="selfcheck"></pre></body></html>\n')


def write(path, title, blocks):
    """Writes the page atomically; a figure whose PNG is missing is kept as an empty image, so
    the page's self-check reports it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, render(title, blocks))
    return path
