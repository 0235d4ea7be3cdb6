"""A single self-contained ``report.html`` of one or more comparisons (:func:`compare`).

Everything is in the one file: images (PNG figures and the GIF animation) are embedded as
base64 ``data:`` URIs, the style sheet is inline, there is no script and no external reference,
so the report opens offline and can be mailed as it is.

Contents: the paper's claims against our numbers, the run statuses, per scenario the tables
(best values highlighted, explicit markers), the comparison figures, the 3-D animation of every
controller, every run's time histories as thumbnails (a click shows the full image, no
script), the resolved scenario YAML; the defaults chosen where the paper is silent (the
:class:`~quadswarm.controllers.abrinftsmc.ABRINFTSMCOptions` with their descriptions, the
baselines' options, the scenario choices); how the baselines were reconstructed and tuned
(``docs/baselines.md`` when it exists); provenance (versions, seeds, date, command line).

The project's Markdown documents are rendered with markdown-it-py, their maths as MathML
(:func:`markdown_to_html`). Images are palette PNGs (:func:`quadswarm.plotting.save_png`).
"""

from __future__ import annotations

import base64
import functools
import html
import importlib.metadata
import itertools
import platform
import re
import sys
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from ..results import package_version, source_revision, write_text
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
    ("attitudes.png", "Attitudes (desired dotted, on top)", "attitudes"),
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
figure.thumb{display:inline-block;width:23.5%;margin:.3em .4% .8em;vertical-align:top}
figure.thumb label{cursor:zoom-in}
input.zoom{display:none}
input.zoom:checked+label img{position:fixed;top:2vh;left:2vw;width:auto;max-width:96vw;
max-height:96vh;z-index:10;background:#fff;box-shadow:0 0 0 100vmax rgba(0,0,0,.55);
cursor:zoom-out}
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


_IDS = itertools.count()


def _figure(path: Path | None, caption: str, thumb: bool = False) -> str:
    """An embedded image with its caption; ``thumb``: shown small, full size on a click (a
    checkbox and CSS, no script)."""
    if path is None or not Path(path).is_file():
        return ""
    img = f'<img src="{_data_uri(Path(path))}" alt="{_e(caption)}">'
    if thumb:
        uid = f"zoom{next(_IDS)}"
        img = (f'<input type="checkbox" class="zoom" id="{uid}"><label for="{uid}" '
               f'title="click to enlarge / shrink">{img}</label>')
    cls = ' class="thumb"' if thumb else ""
    return f"<figure{cls}>{img}<figcaption>{_e(caption)}</figcaption></figure>"


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


# --- Markdown (markdown-it-py) with maths as MathML ------------------------------------------


def markdown_to_html(text: str, base: Path | None = None, heading_offset: int = 0) -> str:
    """CommonMark with pipe tables (markdown-it-py) as HTML; ``$…$`` and ``$$…$$`` maths as
    MathML (latex2mathml), which browsers render without any script or font download.

    Raw HTML is escaped, never passed through. Headings are shifted down by
    ``heading_offset`` levels; links become text ("label (target)"), so that the report has no
    external reference; images relative to ``base`` are embedded as data URIs, others become
    text.
    """
    md = _markdown()
    env = {"base": base}
    tokens = md.parse(text, env)
    for tok in tokens:
        if tok.type in ("heading_open", "heading_close") and heading_offset:
            tok.tag = f"h{min(6, int(tok.tag[1]) + heading_offset)}"
    return md.renderer.render(tokens, md.options, env).strip()


@functools.cache
def _markdown():
    from markdown_it import MarkdownIt
    from mdit_py_plugins.dollarmath import dollarmath_plugin

    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    md.use(dollarmath_plugin, allow_space=True, allow_digits=False, double_inline=True)
    rules = md.add_render_rule
    rules("math_inline", lambda self, t, i, o, e: _mathml(t[i].content, "inline"))
    rules("math_inline_double", lambda self, t, i, o, e: _mathml(t[i].content, "block"))
    rules("math_block", lambda self, t, i, o, e: _mathml(t[i].content, "block") + "\n")
    rules("link_open", lambda self, t, i, o, e: "")
    rules("link_close", lambda self, t, i, o, e: f" ({_e(_link_target(t, i))})")
    rules("image", _md_image)
    return md


def _mathml(tex: str, display: str) -> str:
    from latex2mathml.converter import convert

    try:
        return convert(tex.strip(), display=display)
    except Exception:  # noqa: BLE001 - any TeX it cannot read is shown as code
        return f"<code>{_e(tex)}</code>"


def _link_target(tokens, idx: int) -> str:
    for k in range(idx - 1, -1, -1):
        if tokens[k].type == "link_open":
            return str(tokens[k].attrs.get("href", ""))
    return ""


def _md_image(self, tokens, idx, options, env) -> str:
    tok = tokens[idx]
    src, alt, base = str(tok.attrs.get("src", "")), tok.content, env.get("base")
    if base is not None and not re.match(r"[a-z]+:", src):
        path = (Path(base) / src).resolve()
        if path.is_file() and path.suffix.lower() in (".png", ".gif", ".jpg", ".jpeg"):
            return f'<img src="{_data_uri(path)}" alt="{_e(alt)}" style="max-width:100%">'
    return f"[figure: {_e(alt)} ({_e(src)})]"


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
            out.append(_figure(c.animation, "Animation of the formation flight, every "
                                            "controller side by side (3-D; panels in the order "
                                            f"of the tables, from {first})"))
    if c.run_figures:
        out.append(f'<h3 id="{sid}-runs">Time histories of every run</h3>'
                   "<p>Thumbnails: a click shows the full image, another click closes it. The "
                   "formation, error and distance views of each run are the columns of the "
                   "comparison figures above.</p>")
        for ctrl, figs in c.run_figures.items():
            r = c.runs[ctrl]
            by_name = {Path(p).name: Path(p) for p in figs}
            body = []
            for fname, caption, _ in _RUN_FIGURES:
                if fname not in by_name:
                    continue
                key = fname.removesuffix(".png") if ctrl == PROPOSED else ""
                ref = _paper_ref(sc.name, "history", key)
                body.append(_figure(by_name[fname], f"{ctrl}: {caption}{ref}", thumb=True))
            status = "" if r.ok else f" — {status_text(r.metrics)}"
            out.append(f"<h4>{_e(ctrl)}{_e(status)}</h4><div>{''.join(body)}</div>")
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
        ("source revision", source_revision()),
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
                   f"<td>{_e(', '.join(c.runs))}</td><td><code>{_e(c.out_dir.name)}/</code></td>"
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
