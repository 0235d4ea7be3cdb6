"""A single self-contained ``report.html`` of one or more comparisons (:func:`compare`).

Everything is in the one file: images (PNG figures and the GIF animation) are embedded as
base64 ``data:`` URIs, the style sheet is inline, there is no script and no external reference,
so the report opens offline and can be mailed as it is.

Contents: the paper's claims against our numbers, the run statuses, per scenario the tables
(best values highlighted, explicit markers), the comparison figures, the animation, every run's
figure set, the resolved scenario YAML; the defaults chosen where the paper is silent (the
:class:`~quadswarm.controllers.abrinftsmc.ABRINFTSMCOptions` with their descriptions, the
baselines' options, the scenario choices); how the baselines were reconstructed and tuned
(``docs/baselines.md`` when it exists); provenance (versions, seeds, date, command line).

:func:`markdown_to_html` is a deliberately small Markdown subset (headings, paragraphs, lists,
fenced code, pipe tables, inline code, bold, italics), all text HTML-escaped.
"""

from __future__ import annotations

import base64
import html
import importlib.metadata
import platform
import re
import subprocess
import sys
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from ..results import package_version, write_text
from .claims import PAPER_FIGURES, PAPER_TABLES, PROPOSED, claims
from .tables import (
    baseline_wins_text,
    status_text,
    to_html,
    wins,
)

__all__ = ["markdown_to_html", "render_report", "write_report"]

ROOT = Path(__file__).resolve().parents[3]
"""The source tree (an editable install); ``docs/`` is looked up there."""

_RUN_FIGURES = [
    ("positions.png", "Positions", "positions"),
    ("velocities.png", "Velocities", "velocities"),
    ("attitudes.png", "Attitudes (desired dotted)", "attitudes"),
    ("controls.png", "Control inputs", "controls"),
    ("wind.png", "Wind speed at each follower (Dryden)", "wind"),
    ("formation_3d.png", "Formation, 3-D", "formation"),
    ("formation_top.png", "Formation, top view", "formation"),
    ("formation_errors.png", "Formation errors (inset: zoom window)", "errors"),
    ("distances.png", "Adjacent and leader distances", "errors"),
]

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;
max-width:1400px;padding:0 1.5em 3em;color:#1d1d1f;line-height:1.45}
h1{border-bottom:2px solid #444;padding-bottom:.2em}
h2{border-bottom:1px solid #bbb;margin-top:2.2em}
h3{margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0 1em;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .55em;vertical-align:top}
thead th{background:#f0f0f3}
table.results td{text-align:right;font-variant-numeric:tabular-nums}
table.results caption{text-align:left;font-weight:600;padding:.3em 0}
td.best{background:#dff3df}
td.marker,tr.diverged td{color:#8a1c1c;background:#fbeeee;text-align:left!important}
.verdict-holds{color:#176317;font-weight:600}
.verdict-partly{color:#8a5a00;font-weight:600}
.verdict-no,.verdict-untestable{color:#8a1c1c;font-weight:600}
p.note{font-size:.85em;color:#555;margin-top:-.4em}
pre{background:#f6f6f8;border:1px solid #ddd;padding:.6em;overflow:auto;font-size:.82em}
code{background:#f2f2f4;padding:0 .2em}
figure{margin:.8em 0 1.4em}
figure img{max-width:100%;border:1px solid #e3e3e3}
figcaption{font-size:.88em;color:#444}
details{margin:.6em 0;border:1px solid #ddd;padding:.3em .8em;border-radius:4px}
summary{cursor:pointer;font-weight:600}
nav ul{columns:2}
.status-ok{color:#176317}.status-bad{color:#8a1c1c;font-weight:600}
"""


# --- small helpers --------------------------------------------------------------------------


def _e(text: Any) -> str:
    return html.escape(str(text))


def _data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg",
            ".jpeg": "image/jpeg", ".svg": "image/svg+xml"}.get(path.suffix.lower())
    if mime is None:
        raise ValueError(f"cannot embed {path.name}: unknown image type")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _figure(path: Path | None, caption: str) -> str:
    if path is None or not Path(path).is_file():
        return ""
    return (f'<figure><img src="{_data_uri(Path(path))}" alt="{_e(caption)}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def _git_revision() -> str | None:
    if not (ROOT / ".git").exists():
        return None
    try:
        rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return rev + (" (with uncommitted changes)" if dirty else "")


# --- minimal Markdown -----------------------------------------------------------------------


def _inline(text: str, base: Path | None) -> str:
    """Inline Markdown of one (unescaped) line: code, images, links, bold, italics."""
    out = []
    for k, part in enumerate(re.split(r"(`[^`]*`)", text)):
        if k % 2:
            out.append(f"<code>{_e(part[1:-1])}</code>")
            continue
        s = _e(part)
        s = re.sub(r"!\[([^\]]*)\]\(([^)\s]+)\)", lambda m: _md_image(m, base), s)
        s = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", r"\1 (\2)", s)  # links as text: no hrefs
        s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
        s = re.sub(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])", r"<em>\1</em>", s)
        out.append(s)
    return "".join(out)


def _md_image(m: re.Match, base: Path | None) -> str:
    alt, src = html.unescape(m.group(1)), html.unescape(m.group(2))
    if base is not None and not re.match(r"[a-z]+:", src):
        path = (base / src).resolve()
        if path.is_file() and path.suffix.lower() in (".png", ".gif", ".jpg", ".jpeg"):
            return f'<img src="{_data_uri(path)}" alt="{_e(alt)}" style="max-width:100%">'
    return f"[figure: {_e(alt)} ({_e(src)})]"


def _md_cells(line: str) -> list[str]:
    inner = line.strip().removeprefix("|").removesuffix("|")
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def markdown_to_html(text: str, base: Path | None = None, heading_offset: int = 0) -> str:
    """A small Markdown subset as HTML; every piece of text is escaped.

    Supported: ATX headings (shifted down by ``heading_offset`` levels), paragraphs, ``-``/``*``
    and numbered lists (one level), fenced code blocks, pipe tables, inline code, bold and
    italics. Links become text ("label (target)"); images relative to ``base`` are embedded
    as data URIs, others become text. No raw HTML passes through.
    """
    lines = text.splitlines()
    out: list[str] = []
    para: list[str] = []
    list_tag: str | None = None
    i = 0

    def flush_para() -> None:
        if para:
            out.append("<p>" + " ".join(_inline(p, base) for p in para) + "</p>")
            para.clear()

    def close_list() -> None:
        nonlocal list_tag
        if list_tag:
            out.append(f"</{list_tag}>")
            list_tag = None

    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```"):
            flush_para()
            close_list()
            lang = stripped[3:].strip()
            code = []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith("```"):
                code.append(lines[i])
                i += 1
            cls = f' class="language-{_e(lang)}"' if lang else ""
            out.append(f"<pre><code{cls}>{_e(chr(10).join(code))}</code></pre>")
            i += 1
            continue
        m = re.match(r"(#{1,6})\s+(.*)", stripped)
        if m:
            flush_para()
            close_list()
            level = min(6, len(m.group(1)) + heading_offset)
            out.append(f"<h{level}>{_inline(m.group(2), base)}</h{level}>")
            i += 1
            continue
        if (stripped.startswith("|") and i + 1 < len(lines)
                and re.fullmatch(r"\|?(\s*:?-+:?\s*\|)+\s*:?-*:?\s*\|?", lines[i + 1].strip())):
            flush_para()
            close_list()
            head = _md_cells(stripped)
            rows = []
            i += 2
            while i < len(lines) and lines[i].strip().startswith("|"):
                rows.append(_md_cells(lines[i]))
                i += 1
            out.append("<table><thead><tr>" + "".join(f"<th>{_inline(c, base)}</th>"
                                                     for c in head) + "</tr></thead><tbody>")
            for r in rows:
                out.append("<tr>" + "".join(f"<td>{_inline(c, base)}</td>" for c in r)
                           + "</tr>")
            out.append("</tbody></table>")
            continue
        m = re.match(r"([-*+]|\d+[.)])\s+(.*)", stripped)
        if m and not stripped.startswith("**"):
            flush_para()
            tag = "ol" if m.group(1)[0].isdigit() else "ul"
            if list_tag != tag:
                close_list()
                out.append(f"<{tag}>")
                list_tag = tag
            item = [m.group(2)]
            i += 1
            while (i < len(lines) and lines[i].startswith((" ", "\t")) and lines[i].strip()
                   and not re.match(r"([-*+]|\d+[.)])\s+", lines[i].strip())):
                item.append(lines[i].strip())
                i += 1
            out.append("<li>" + " ".join(_inline(x, base) for x in item) + "</li>")
            continue
        if not stripped:
            flush_para()
            close_list()
            i += 1
            continue
        if list_tag:
            close_list()
        para.append(stripped)
        i += 1
    flush_para()
    close_list()
    return "\n".join(out)


# --- sections -------------------------------------------------------------------------------


def _status_cell(r) -> str:
    cls = "status-ok" if r.ok else "status-bad"
    text = status_text(r.metrics)
    extra = "" if r.ok else f" — {r.message}"
    return f'<span class="{cls}">{_e(text)}</span>{_e(extra)}'


def _summary(comparisons) -> str:
    out = ["<h2 id=\"summary\">Summary: the paper's claims and our numbers</h2>",
           "<p>The numeric entries of the paper's Tables 2-5 did not survive the extraction of "
           "its text, so the comparison below is with the paper's <em>stated</em> results. "
           "Our settling time and RMSE definitions are given with the tables. The baselines "
           "PCFSMC and DRFC are reconstructions (the paper gives neither their laws nor their "
           "gains); PID is an extra, classical reference. “A baseline wins” lists every "
           "table column in which another controller has the lowest value.</p>"]
    out.append("<table><thead><tr><th>scenario</th><th>claim</th><th>the paper says</th>"
               "<th>our numbers</th><th>verdict</th></tr></thead><tbody>")
    for c in comparisons:
        rows = claims(c)
        for k, (claim, says, ours, verdict) in enumerate(rows):
            first = (f'<th rowspan="{len(rows)}"><a href="#{_slug(c.scenario.name)}">'
                     f"{_e(c.scenario.name)}</a></th>" if k == 0 else "")
            out.append(f"<tr>{first}<td>{_e(claim)}</td><td>{_e(says)}</td><td>{ours}</td>"
                       f"<td>{verdict}</td></tr>")
    out.append("</tbody></table>")
    out.append("<h3>Run status</h3><table><thead><tr><th>scenario</th><th>controller</th>"
               "<th>status</th><th>simulation wall time [s]</th><th>× real time</th>"
               "</tr></thead><tbody>")
    for c in comparisons:
        for ctrl, r in c.runs.items():
            out.append(f"<tr><td>{_e(c.scenario.name)}</td><td>{_e(ctrl)}</td>"
                       f"<td>{_status_cell(r)}</td><td>{r.wall_time_s:.2f}</td>"
                       f"<td>{r.real_time_factor:,.0f}</td></tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _paper_ref(scenario: str, kind: str, key: str) -> str:
    num = PAPER_FIGURES.get(scenario, {}).get(kind, {}).get(key)
    return f" (cf. paper Fig. {num})" if num else ""


def _scenario_section(c) -> str:
    sc = c.scenario
    sid = _slug(sc.name)
    out = [f'<h2 id="{sid}">Scenario {_e(sc.name)}</h2>']
    if sc.description:
        out.append(f"<p>{_e(sc.description)}</p>")
    zoom = f"{c.zoom[0]:g}–{c.zoom[1]:g} s" if c.zoom else "none"
    out.append(f"<p>Seed {sc.seed}, {sc.duration_s:g} s at dt = {sc.dt_s:g} s (recorded every "
               f"{sc.record_period_s:g} s); transient {sc.metrics.transient_s:g} s; zoom "
               f"window {zoom}. Every controller flies this identical scenario: same seed, "
               "plant, parameter uncertainty, disturbance realization, sampling and "
               "duration.</p>")
    bad = [(n, r) for n, r in c.runs.items() if not r.ok]
    for n, r in bad:
        out.append(f'<p class="status-bad">{_e(n)}: {_e(status_text(r.metrics))} — '
                   f"{_e(r.message)}. Its tables rows say so; its figures show the history up "
                   "to the divergence.</p>")

    out.append(f'<h3 id="{sid}-tables">Tables</h3>')
    paper_tables = PAPER_TABLES.get(sc.name, {})
    for key, table in c.tables.items():
        ref = paper_tables.get("rmse" if key.startswith("rmse") else key)
        if ref:
            out.append(f"<p>Cf. paper Table {ref}.</p>")
        out.append(to_html(table))
    win_lines = baseline_wins_text(c.tables, PROPOSED)
    if win_lines:
        out.append("<p><strong>Where another controller wins:</strong></p><ul>"
                   + "".join(f"<li>{_e(x)}</li>" for x in win_lines) + "</ul>")
    elif PROPOSED in c.runs and any(wins(t, PROPOSED) for t in c.tables.values()):
        out.append(f"<p>{_e(PROPOSED)} has the lowest value in every column with a "
                   "comparable value.</p>")

    if c.figures or c.animation:
        out.append(f'<h3 id="{sid}-figures">Comparison figures</h3>')
        caps = {
            "formation": "Formation flight per controller, 3-D (top) and top view (bottom)"
                         + _paper_figs(sc.name, "formation", c.runs),
            "errors": "Formation errors per controller with the zoomed window"
                      + _paper_figs(sc.name, "errors", c.runs, "a"),
            "distances": "Adjacent and leader distances per controller"
                         + _paper_figs(sc.name, "errors", c.runs, "b"),
            "overlay": "All controllers on one axis: norm of the formation error per follower "
                       "(log scale) and the altitude error in the zoom window",
        }
        for key, path in c.figures.items():
            out.append(_figure(path, caps.get(key, key)))
        if c.animation is not None:
            first = next(iter(c.runs))
            out.append(_figure(c.animation, f"Animation of the formation flight, {first}: "
                                            "top view and altitude"))
    if c.run_figures:
        out.append(f'<h3 id="{sid}-runs">Figures of every run</h3>')
        for ctrl, figs in c.run_figures.items():
            r = c.runs[ctrl]
            by_name = {Path(p).name: Path(p) for p in figs}
            body = []
            for fname, caption, kind in _RUN_FIGURES:
                if fname not in by_name:
                    continue
                key = ctrl if kind in ("formation", "errors") else (
                    fname.removesuffix(".png") if ctrl == PROPOSED else "")
                ref = _paper_ref(sc.name, "history" if kind not in ("formation", "errors")
                                 else kind, key)
                body.append(_figure(by_name[fname], f"{ctrl}: {caption}{ref}"))
            status = "" if r.ok else f" — {status_text(r.metrics)}"
            out.append(f"<details><summary>{_e(ctrl)}{_e(status)} ({len(body)} figures)"
                       f"</summary>{''.join(body)}</details>")
    yaml_text = next(iter(c.runs.values())).dataset.attrs.get("scenario_yaml", sc.to_yaml())
    out.append(f'<h3 id="{sid}-definition">Definition</h3>'
               "<p>The fully resolved scenario (dataset attribute <code>scenario_yaml</code> of "
               f"the first run; the runs differ only in <code>controller</code>).</p>"
               f"<pre>{_e(yaml_text)}</pre>")
    return "\n".join(out)


def _paper_figs(scenario: str, kind: str, runs, panel: str = "") -> str:
    nums = [(ctrl, PAPER_FIGURES.get(scenario, {}).get(kind, {}).get(ctrl)) for ctrl in runs]
    nums = [(ctrl, n) for ctrl, n in nums if n]
    if not nums:
        return ""
    return " (cf. paper " + ", ".join(f"Fig. {n}{panel} for {ctrl}" for ctrl, n in nums) + ")"


def _options_table(model: type[BaseModel], overrides: Mapping[str, Any] | None = None,
                   override_label: str = "") -> str:
    head = "<tr><th>option</th><th>default</th>"
    if overrides:
        head += f"<th>{_e(override_label)}</th>"
    head += "<th>description</th></tr>"
    rows = []
    for name, info in model.model_fields.items():
        default = info.get_default(call_default_factory=True)
        cells = f"<td><code>{_e(name)}</code></td><td><code>{_e(_plain(default))}</code></td>"
        if overrides:
            v = overrides.get(name)
            cells += f"<td>{'<code>' + _e(_plain(v)) + '</code>' if name in overrides else ''}"
            cells += "</td>"
        desc = info.description or "–"
        rows.append(f"<tr>{cells}<td>{_e(desc)}</td></tr>")
    return f"<table><thead>{head}</thead><tbody>{''.join(rows)}</tbody></table>"


def _plain(value: Any) -> Any:
    if value is None:
        return "null"
    if isinstance(value, tuple):
        return list(value)
    return value


def _preset_comments(name: str) -> list[str]:
    try:
        text = (resources.files("quadswarm.presets") / f"{name}.yaml").read_text()
    except (FileNotFoundError, OSError):
        return []
    lines = [line.strip().lstrip("#").strip() for line in text.splitlines()
             if line.lstrip().startswith("#")]
    return [" ".join(x for x in lines if x)] if any(lines) else []


def _defaults_section(comparisons) -> str:
    from ..controllers import REGISTRY
    from ..controllers.abrinftsmc import LITERAL_OPTIONS, ABRINFTSMCOptions

    out = ['<h2 id="defaults">Defaults chosen where the paper is silent</h2>',
           "<h3>ABRINFTSMC options (<code>ABRINFTSMCOptions</code>)</h3>",
           "<p>Gains default to the paper's section VI; the open choices are named options. "
           "The column “literal reading” gives the values of the variant "
           "<code>abrinftsmc-literal</code> (the most literal reading of the paper).</p>",
           _options_table(ABRINFTSMCOptions, LITERAL_OPTIONS, "literal reading")]
    doc = ROOT / "docs" / "abrinftsmc.md"
    if doc.is_file():
        out.append("<details><summary>docs/abrinftsmc.md: the implementation and the paper's "
                   "open points</summary>"
                   + markdown_to_html(doc.read_text(encoding="utf-8"), doc.parent, 2)
                   + "</details>")
    out.append("<h3>Scenario choices</h3>")
    for c in comparisons:
        sc = c.scenario
        comments = _preset_comments(sc.name)
        m = sc.metrics
        items = [f"<li>{_e(x)}</li>" for x in comments]
        items.append(f"<li>Metrics: transient {m.transient_s:g} s; settling band "
                     f"{m.settling_band:g} of the reference |e| ({_e(m.settling_reference)}), "
                     f"floor {m.settling_floor_m:g} m.</li>")
        first = next(iter(c.runs.values()), None)
        if first is not None:
            items.append(f"<li>Settling time: {_e(first.metrics.get('settling_definition'))}."
                         "</li>")
        if sc.controller_options:
            items.append("<li>Controller options set by the scenario: <code>"
                         f"{_e(sc.controller_options)}</code></li>")
        out.append(f"<h4>{_e(sc.name)}</h4><ul>{''.join(items)}</ul>")
    shown = {spec.options_model for spec in REGISTRY.values() if spec.name == PROPOSED}
    ctrls = [n for c in comparisons for n in c.runs]
    for name in dict.fromkeys(ctrls):
        spec = REGISTRY.get(name)
        if spec is None or spec.options_model in shown:
            continue
        shown.add(spec.options_model)
        out.append(f"<h3>{_e(name)} options (<code>{_e(spec.options_model.__name__)}</code>)"
                   f"</h3><p>{_e(spec.summary)}</p>"
                   + _options_table(spec.options_model, spec.option_defaults or None,
                                    f"{name} variant"))
    return "\n".join(out)


def _baselines_section(comparisons, baselines_doc: Path | None) -> str:
    from ..controllers import REGISTRY

    out = ['<h2 id="baselines">How the baselines were reconstructed and tuned</h2>']
    path = baselines_doc if baselines_doc is not None else ROOT / "docs" / "baselines.md"
    if path.is_file():
        out.append(f"<p>From <code>{_e(path.name)}</code>:</p>")
        out.append(markdown_to_html(path.read_text(encoding="utf-8"), path.parent, 2))
    else:
        out.append("<p><code>docs/baselines.md</code> was not found when this report was "
                   "written; the registered descriptions follow. The paper identifies PCFSMC "
                   "as Khodaverdian et al. 2024 [35] and DRFC as [34] (not identified); "
                   "neither text is available, so both are reconstructions from the paper's "
                   "description (paper-notes §9).</p>")
    names = dict.fromkeys(n for c in comparisons for n in c.runs)
    out.append("<table><thead><tr><th>controller</th><th>summary</th></tr></thead><tbody>"
               + "".join(f"<tr><td><code>{_e(n)}</code></td><td>"
                         f"{_e(REGISTRY[n].summary if n in REGISTRY else '')}</td></tr>"
                         for n in names)
               + "</tbody></table>")
    return "\n".join(out)


def _provenance_section(comparisons, command_line: str | None, elapsed_s: float | None) -> str:
    rows = [
        ("quadswarm", package_version()),
        ("source revision", _git_revision() or "unknown (not a git checkout)"),
        ("date (UTC)", datetime.now(UTC).isoformat(timespec="seconds")),
        ("command line", command_line or " ".join(sys.argv)),
        ("python", f"{platform.python_version()} ({platform.python_implementation()})"),
        ("platform", platform.platform()),
    ]
    rows += [(dist, _version(dist)) for dist in ("numpy", "numba", "scipy", "xarray",
                                                 "matplotlib", "pydantic", "netCDF4")]
    if elapsed_s is not None:
        rows.append(("total wall time", f"{elapsed_s:.1f} s"))
    out = ['<h2 id="provenance">Provenance</h2><table><tbody>']
    out += [f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows]
    out.append("</tbody></table>")
    out.append("<table><thead><tr><th>scenario</th><th>seed</th><th>controllers</th>"
               "<th>output folder</th><th>wall time per stage [s]</th></tr></thead><tbody>")
    for c in comparisons:
        stages = ", ".join(f"{k} {v:.1f}" for k, v in c.timings_s.items())
        out.append(f"<tr><td>{_e(c.scenario.name)}</td><td>{c.scenario.seed}</td>"
                   f"<td>{_e(', '.join(c.runs))}</td><td><code>{_e(c.out_dir)}</code></td>"
                   f"<td>{_e(stages)}</td></tr>")
    out.append("</tbody></table><p>Each run folder holds <code>timeseries.nc</code>, "
               "<code>metrics.json</code> and <code>scenario.yaml</code> (which reproduces the "
               "run: <code>quadswarm run &lt;folder&gt;/scenario.yaml</code>).</p>")
    return "\n".join(out)


# --- the report -----------------------------------------------------------------------------


def render_report(
    comparisons: Sequence[Any],
    *,
    title: str = "quadswarm: reproduction of Ccari et al. 2024, section VI",
    command_line: str | None = None,
    elapsed_s: float | None = None,
    baselines_doc: str | Path | None = None,
) -> str:
    """The HTML text of the report of ``comparisons`` (:class:`quadswarm.study.ComparisonResult`).

    Parameters
    ----------
    comparisons : sequence of ComparisonResult
        One per scenario, in report order.
    title : str
        Page title.
    command_line : str, optional
        Recorded in the provenance (default ``sys.argv``).
    elapsed_s : float, optional
        Total wall time, recorded in the provenance.
    baselines_doc : path, optional
        Markdown file on the baselines; default ``docs/baselines.md`` of the source tree.
    """
    if not comparisons:
        raise ValueError("a report needs at least one comparison")
    doc = Path(baselines_doc) if baselines_doc is not None else None
    nav = ['<nav><ul><li><a href="#summary">Summary: claims and numbers</a></li>']
    nav += [f'<li><a href="#{_slug(c.scenario.name)}">Scenario {_e(c.scenario.name)}</a></li>'
            for c in comparisons]
    nav += ['<li><a href="#defaults">Defaults where the paper is silent</a></li>',
            '<li><a href="#baselines">Baselines</a></li>',
            '<li><a href="#provenance">Provenance</a></li></ul></nav>']
    body = [
        f"<h1>{_e(title)}</h1>",
        "<p>L. F. C. Ccari et al., “Distributed Robust Adaptive Control …” (ABRINFTSMC "
        "formation control of quadcopters), IEEE Access 12, 2024, section VI: scenarios, "
        "comparison tables 2-5 and figures 3-23, flown again with quadswarm.</p>",
        "\n".join(nav),
        _summary(comparisons),
        *(_scenario_section(c) for c in comparisons),
        _defaults_section(comparisons),
        _baselines_section(comparisons, doc),
        _provenance_section(comparisons, command_line, elapsed_s),
    ]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">"
            f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def write_report(comparisons: Sequence[Any], target: str | Path, **kwargs: Any) -> Path:
    """Write :func:`render_report` to ``target`` atomically; returns ``target``."""
    return write_text(render_report(comparisons, **kwargs), Path(target))
