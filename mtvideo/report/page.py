"""The HTML around the figures: one page, its style and the few lines of script that sort a
table, all inline. Tables take the cells as the CSVs wrote them, so the report shows the same
numbers."""

from __future__ import annotations

from collections.abc import Sequence
from html import escape

STYLE = """
body{font:14px/1.4 system-ui,sans-serif;margin:24px;color:#222;max-width:1200px}
h1{font-size:22px}h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:13px}td,th{padding:3px 8px;border:1px solid #ddd}
th{background:#f3f3f3;cursor:pointer;user-select:none}td.n{text-align:right}
.grid{stroke:#eee}.box{fill:none;stroke:#999}svg text{font-size:11px;fill:#333}
svg text.onimg{font-size:13px;fill:#fff;stroke:#000;stroke-width:.4px}
.figs{display:flex;flex-wrap:wrap;gap:20px}.wide{overflow-x:auto}.note{color:#666;font-size:12px}
"""

#: sort a table by the clicked column: numbers numerically, empty cells last
SCRIPT = """
document.querySelectorAll('table.sortable th').forEach(function(th, col) {
  th.addEventListener('click', function() {
    var body = th.closest('table').tBodies[0], rows = Array.from(body.rows);
    var dir = th.dataset.dir === 'up' ? -1 : 1; th.dataset.dir = dir > 0 ? 'up' : 'down';
    var key = function(r) { var t = r.cells[col].textContent, v = parseFloat(t);
      return t === '' ? null : (isNaN(v) ? t : v); };
    rows.sort(function(a, b) { var x = key(a), y = key(b);
      if (x === null) return 1; if (y === null) return -1;
      return (x < y ? -1 : x > y ? 1 : 0) * dir; });
    rows.forEach(function(r) { body.appendChild(r); });
  });
});
"""


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def table(
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    sortable: bool = False,
    table_id: str = "",
    raw_html: bool = False,
) -> str:
    """An HTML table of text cells (numbers right-aligned); ``raw_html`` keeps the cells'
    markup (links), which the caller has escaped."""
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = []
    for row in rows:
        cells = []
        for cell in row:
            cls = ' class="n"' if _numeric(cell) else ""
            cells.append(f"<td{cls}>{cell if raw_html else escape(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    attrs = (' class="sortable"' if sortable else "") + (f' id="{table_id}"' if table_id else "")
    return (
        f'<div class="wide"><table{attrs}><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table></div>"
    )


def section(title: str, body: str, section_id: str) -> str:
    return f'<section id="{section_id}"><h2>{escape(title)}</h2>{body}</section>'


def figure_row(*parts: str) -> str:
    """Sections side by side where the window is wide enough."""
    return '<div class="figs">' + "".join(parts) + "</div>"


def page(title: str, intro: str, sections: Sequence[str]) -> str:
    """The whole document."""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>"
        f"<h1>{escape(title)}</h1>{intro}{''.join(sections)}"
        f"<script>{SCRIPT}</script></body></html>\n"
    )
