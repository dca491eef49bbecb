"""``report.html``: one self-contained page (figures embedded as data URIs), one section
per experiment, the thesis's numbers beside mechacell's, and every mismatch stated."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from .results import ExperimentResult

__all__ = ["render_report", "CSS", "data_uri", "html_table", "html_figure"]

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#222;
     background:#fafafa;line-height:1.45}
main{max-width:1100px;margin:0 auto;padding:1rem 1.2rem 3rem}
h1{font-size:1.6rem} h2{font-size:1.25rem;border-bottom:2px solid #ddd;padding-bottom:.2rem}
section{background:#fff;border:1px solid #e3e3e3;border-radius:6px;padding:.6rem 1rem 1rem;
        margin:1.2rem 0}
.scroll{overflow-x:auto;max-height:32rem;overflow-y:auto}
table{border-collapse:collapse;font-size:.85rem;width:100%}
th,td{border-bottom:1px solid #eee;padding:.2rem .45rem;text-align:right;white-space:nowrap}
th{background:#f2f2f2;position:sticky;top:0} td.l,th.l{text-align:left}
tr.fail td{background:#fff1f0} tr.pass td.flag{color:#137333} tr.fail td.flag{color:#b3261e}
figure{margin:.8rem 0} figure img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:.85rem;color:#555}
.failed{color:#b3261e;font-weight:600} .ok{color:#137333;font-weight:600}
nav a{margin-right:.8rem}
.cause{font-size:.75rem;color:#7a4f01;white-space:normal;max-width:28rem}
"""


def data_uri(path: str) -> str:
    """A PNG file as a data URI, so the page carries its figures."""
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return f"data:image/png;base64,{data}"


def html_table(head, rows) -> str:
    """A scrolling table: ``head`` escaped, the cells as given (HTML)."""
    th = "".join(f'<th class="{"l" if i == 0 else ""}">{html.escape(h)}</th>'
                 for i, h in enumerate(head))
    body = "".join("<tr>" + "".join(f'<td class="{"l" if i == 0 else ""}">{c}</td>'
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f'<div class="scroll"><table><thead><tr>{th}</tr></thead><tbody>{body}' \
           "</tbody></table></div>"


def html_figure(fig, caption: str, tmp: Path, name: str) -> str:
    """``fig`` saved into ``tmp`` and embedded as a data URI, with its caption."""
    from .figures import plt

    path = tmp / f"{name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return (f'<figure><img alt="{html.escape(caption)}" src="{data_uri(str(path))}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _fmt(x) -> str:
    if x is None:
        return "–"
    if isinstance(x, float):
        return f"{x:.3g}" if abs(x) < 1e-3 and x != 0 else f"{x:.3f}".rstrip("0").rstrip(".")
    return html.escape(str(x))


def _section(r: ExperimentResult) -> str:
    ok, n = r.counts()
    state = (f'<span class="failed">failed: {html.escape(r.error or "")}</span>'
             if r.status == "failed" else
             (f'<span class="ok">{ok} of {n} published numbers within tolerance</span>'
              if n else "beyond the thesis: mechacell's numbers only"))
    parts = [f'<section id="{r.name}" class="experiment"><h2>{html.escape(r.title)}</h2>',
             f"<p>{state} · {r.seconds:.1f} s</p>"]
    if r.numbers:
        rows = []
        for x in r.numbers:
            cls = "" if x.ok is None else ("pass" if x.ok else "fail")
            flag = {None: "", True: "✓", False: "✗"}[x.ok]
            tol = ("≤ thesis" if x.mode == "at_most" else
                   ("±" + _fmt(x.tolerance) if x.tolerance is not None else "–"))
            cause = (f'<div class="cause">{html.escape(x.cause)}</div>' if x.cause else "")
            rows.append(f'<tr class="{cls}"><td class="l" title="{html.escape(x.source)}">'
                        f'{html.escape(x.label())}</td>'
                        f'<td class="l">{html.escape(x.quantity)}{cause}</td>'
                        f"<td>{_fmt(x.thesis)}</td><td>{_fmt(x.ours)}</td>"
                        f"<td>{_fmt(x.difference)}</td>"
                        f"<td>{tol}</td><td class=\"l\">{html.escape(x.unit)}</td>"
                        f'<td class="flag">{flag}</td></tr>')
        parts.append('<div class="scroll"><table class="numbers"><thead><tr>'
                     '<th class="l">case</th><th class="l">quantity</th><th>thesis</th>'
                     '<th>mechacell</th><th>difference</th><th>tolerance</th>'
                     '<th class="l">unit</th><th>pass</th></tr></thead><tbody>'
                     + "".join(rows) + "</tbody></table></div>")
    if r.mismatches:
        parts.append("<h3>Mismatches and their causes</h3><ul class=\"mismatches\">"
                     + "".join(f"<li>{html.escape(m)}</li>" for m in r.mismatches) + "</ul>")
    if r.notes:
        parts.append("<ul class=\"notes\">" + "".join(f"<li>{html.escape(m)}</li>"
                                                      for m in r.notes) + "</ul>")
    for path, caption in r.figures:
        parts.append(f'<figure><img alt="{html.escape(caption)}" src="{data_uri(path)}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append("</section>")
    return "\n".join(parts)


def render_report(results: list[ExperimentResult], profile: str, path: Path,
                  version: str) -> Path:
    nav = " ".join(f'<a href="#{r.name}">{html.escape(r.name)}</a>' for r in results)
    body = "\n".join(_section(r) for r in results)
    page = (f"<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>mechacell reproduce ({profile})</title><style>{CSS}</style></head>"
            f"<body><main><h1>mechacell {html.escape(version)}: the thesis reproduced "
            f"({html.escape(profile)} profile)</h1><nav>{nav}</nav>{body}</main></body></html>")
    path.write_text(page, encoding="utf-8")
    return path
