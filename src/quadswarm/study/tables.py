"""Comparison tables of the paper (Tables 2-5): settling time and RMSE per agent and axis.

A table is built from a mapping *controller name → metrics dict* (the ``metrics.json`` schema of
:func:`quadswarm.metrics.compute_metrics`): one row per controller, one column per agent and axis
of the formation error, ``e_x1, e_y1, e_z1, e_x2, …`` (the paper's layout).

Nothing is ever printed as a silent NaN:

- a settling time of ``None`` (the error never stays in the band) is the marker
  :data:`NOT_SETTLED` ("did not settle") in Markdown and HTML and "n.s." in LaTeX, with a note
  (in the CSV and tidy tables: an empty cell / NaN, and ``settled`` false);
- a missing value of a run that finished (e.g. no sample after the transient in a short run) is
  :data:`NOT_AVAILABLE` ("n/a"), with a note;
- a diverged run keeps its row, which says "diverged at t = … s" (its values, computed on the
  truncated history, are not comparable and are not shown).

The lowest value of each column (among the runs that finished, when at least two have a value)
is the best: bold in Markdown (``**…**``), HTML (``<strong>``) and LaTeX (``\\textbf``).
:func:`wins` lists, per column, which controller is best, so that the report can say where a
baseline beats the proposed method.

Views: :func:`tidy_frame` (one row per scenario, controller, agent, axis and metric, numeric
dtypes, a ``settled`` flag; written as CSV and Parquet by :func:`write_tidy`), and made from the
same rows with pandas: :func:`wide_frame` and its CSV (:func:`to_csv`, numeric, empty cells for
missing values), :func:`to_markdown`, :func:`to_latex` (a floating booktabs table with caption,
label and units); :func:`to_html` for the report. :func:`write_table` writes the CSV, Markdown and
LaTeX views atomically.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pandas as pd

from ..results import atomic_path, write_text

__all__ = [
    "DIVERGED",
    "NOT_AVAILABLE",
    "NOT_SETTLED",
    "TIDY_COLUMNS",
    "Row",
    "Table",
    "Win",
    "baseline_wins_text",
    "divergence_time",
    "format_value",
    "rmse_table",
    "settling_table",
    "status_text",
    "tables_for",
    "tex_escape",
    "tidy_frame",
    "to_csv",
    "to_html",
    "to_latex",
    "to_markdown",
    "read_tidy",
    "wide_frame",
    "wins",
    "write_table",
    "write_tidy",
]

NOT_SETTLED = "did not settle"
"""Marker of a settling time of ``None`` (Markdown, HTML)."""

NOT_SETTLED_TEX = "n.s."
"""The same marker in LaTeX (explained in a table note)."""

NOT_AVAILABLE = "n/a"
"""Marker of any other missing value of a finished run."""

DIVERGED = "diverged"
"""Value cells of a diverged run (CSV); its status cell says when."""

Kind = Literal["settling_time", "rmse", "rmse_after_transient"]
_METRIC_KEY = {
    "settling_time": "settling_time_s",
    "rmse": "rmse_m",
    "rmse_after_transient": "rmse_after_transient_m",
}
_DIVERGED_AT = re.compile(r"diverged at t = ([-+0-9.eE]+) s")


# --- the table model ------------------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    """One controller's row: values per column (``None``: missing), and its run status."""

    controller: str
    values: tuple[float | None, ...]
    status: str = "ok"
    message: str = ""

    @property
    def ok(self) -> bool:
        """True for a run that finished (its values are comparable)."""
        return self.status == "ok"


@dataclass(frozen=True)
class Table:
    """A comparison table; build it with :func:`settling_table` or :func:`rmse_table`."""

    kind: Kind
    title: str
    unit: str
    columns: tuple[str, ...]
    """Column names ``e_x1, e_y1, e_z1, e_x2, …``."""
    agents_axes: tuple[tuple[str, str], ...]
    """(agent, axis) of every column."""
    rows: tuple[Row, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    digits: int = 3
    """Significant digits shown in Markdown, LaTeX and HTML (CSV keeps 6)."""

    def best(self) -> tuple[frozenset[int], ...]:
        """Per column, the indices of the rows holding the lowest value (as displayed).

        Only finished runs compete. In a settling-time table "did not settle" competes as
        the worst value; elsewhere a missing value does not compete. A column is marked only
        when at least two rows compete and one of them has a value; ties are all marked.
        """
        out = []
        for k in range(len(self.columns)):
            cand = {}
            for i, r in enumerate(self.rows):
                if not r.ok:
                    continue
                if r.values[k] is not None:
                    cand[i] = float(_fmt(r.values[k], self.digits))
                elif self.kind == "settling_time":
                    cand[i] = math.inf
            low = min(cand.values(), default=math.inf)
            if len(cand) < 2 or not math.isfinite(low):
                out.append(frozenset())
                continue
            out.append(frozenset(i for i, v in cand.items() if v == low))
        return tuple(out)


@dataclass(frozen=True)
class Win:
    """The best controller(s) of one column; see :func:`wins`."""

    column: str
    best: tuple[str, ...]
    best_value: float
    reference: str
    reference_value: float | None
    """The reference controller's value (``None``: missing, e.g. did not settle)."""

    @property
    def reference_wins(self) -> bool:
        """True when the reference controller is among the best."""
        return self.reference in self.best


def divergence_time(metrics: Mapping[str, Any]) -> float | None:
    """Time [s] at which a diverged run diverged, from its message (or its last sample)."""
    m = _DIVERGED_AT.search(str(metrics.get("message", "")))
    if m:
        try:
            return float(m.group(1))
        except ValueError:
            pass
    duration = metrics.get("duration_s")
    return float(duration) if duration is not None else None


def status_text(metrics: Mapping[str, Any]) -> str:
    """``"ok"``, or ``"diverged at t = 1.598 s"`` for a diverged run (or its raw status)."""
    status = str(metrics.get("status", "ok")) or "ok"
    if status == "ok":
        return "ok"
    if status == "diverged":
        t = divergence_time(metrics)
        return f"diverged at t = {t:.3f} s" if t is not None else "diverged"
    return status


def _columns(metrics: Mapping[str, Mapping[str, Any]], key: str) -> list[tuple[str, str]]:
    """(agent, axis) pairs, agent-major, from the first metrics dict that has any."""
    for m in metrics.values():
        per_agent = m.get(key) or {}
        if per_agent:
            return [(a, ax) for a, axes in per_agent.items() for ax in axes]
    return []


def _table(kind: Kind, metrics: Mapping[str, Mapping[str, Any]], title: str, unit: str,
           notes: list[str]) -> Table:
    if not metrics:
        raise ValueError("a table needs the metrics of at least one controller")
    key = _METRIC_KEY[kind]
    cols = _columns(metrics, key)
    rows = []
    for name, m in metrics.items():
        per_agent = m.get(key) or {}
        values = []
        for a, ax in cols:
            v = (per_agent.get(a) or {}).get(ax)
            values.append(float(v) if v is not None and math.isfinite(float(v)) else None)
        status = str(m.get("status", "ok")) or "ok"
        rows.append(Row(name, tuple(values), status, str(m.get("message", ""))))
    if any(r.ok and None in r.values for r in rows):
        if kind == "settling_time":
            notes.append(f"{NOT_SETTLED} (LaTeX: {NOT_SETTLED_TEX}): the error is outside the "
                         "band at the end of the run.")
        else:
            notes.append(f"{NOT_AVAILABLE}: no sample in the window (run shorter than it).")
    for r in rows:
        if not r.ok:
            notes.append(f"{r.controller}: {r.message or r.status}; its values over the "
                         "truncated history are not comparable and not shown.")
    return Table(kind, title, unit, tuple(f"e_{ax}{a}" for a, ax in cols), tuple(cols),
                 tuple(rows), tuple(notes))


def settling_table(metrics: Mapping[str, Mapping[str, Any]], title: str | None = None) -> Table:
    """Settling time [s] per controller, agent and axis (paper Tables 2 and 4).

    Parameters
    ----------
    metrics : mapping
        Controller name → metrics dict (``metrics.json`` schema); the row order is kept.
    title : str, optional
        Table caption; default "Settling time [s]".
    """
    notes = []
    first = next(iter(metrics.values()), {})
    if first.get("settling_definition"):
        notes.append(f"Settling time: {first['settling_definition']}.")
    return _table("settling_time", metrics, title or "Settling time [s]", "s", notes)


def rmse_table(metrics: Mapping[str, Mapping[str, Any]], after_transient: bool = False,
               title: str | None = None) -> Table:
    """RMSE [m] of the formation error per controller, agent and axis (paper Tables 3 and 5).

    Parameters
    ----------
    metrics : mapping
        Controller name → metrics dict; the row order is kept.
    after_transient : bool
        Over the samples with ``t ≥ transient_s`` instead of the whole run.
    title : str, optional
        Table caption; default names the window.
    """
    first = next(iter(metrics.values()), {})
    if after_transient:
        t0 = first.get("transient_s")
        window = f"t ≥ {t0:g} s" if t0 is not None else "after the transient"
        kind: Kind = "rmse_after_transient"
        default = f"RMSE of the formation error after the transient ({window}) [m]"
    else:
        kind, default = "rmse", "RMSE of the formation error, whole run [m]"
    return _table(kind, metrics, title or default, "m", [])


def wins(table: Table, reference: str = "abrinftsmc") -> list[Win]:
    """Per column with a marked best value: who is best, and the ``reference``'s value.

    Columns where ``reference`` is not among the best are those where another controller
    (a baseline) wins; with ``reference`` absent from the table every column is such a column.
    """
    ref_row = next((r for r in table.rows if r.controller == reference), None)
    out = []
    for k, best in enumerate(table.best()):
        if not best:
            continue
        names = tuple(table.rows[i].controller for i in sorted(best))
        value = table.rows[min(best)].values[k]
        ref_value = ref_row.values[k] if ref_row is not None and ref_row.ok else None
        out.append(Win(table.columns[k], names, float(value), reference, ref_value))
    return out


# --- formatting -----------------------------------------------------------------------------


def format_value(v: float | None, digits: int = 3) -> str:
    """``digits`` significant digits, fixed notation from 1e-4 to 1e6, else an exponent.

    ``None`` gives an empty string (callers print their own marker).
    """
    return _fmt(v, digits)


def _fmt(v: float | None, digits: int) -> str:
    if v is None:
        return ""
    if v == 0:
        return "0"
    mag = math.floor(math.log10(abs(v)))
    if -4 <= mag < 6:
        decimals = max(0, digits - 1 - mag)
        return f"{v:.{decimals}f}"
    return f"{v:.{digits - 1}e}"


def _cell(table: Table, row: Row, k: int, missing_settling: str) -> str:
    if not row.ok:
        return DIVERGED
    v = row.values[k]
    if v is None:
        return missing_settling if table.kind == "settling_time" else NOT_AVAILABLE
    return _fmt(v, table.digits)


def _row_status(r: Row) -> str:
    return status_text({"status": r.status, "message": r.message})


def _md_escape(s: str) -> str:
    return s.replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("_", "\\_")


_TEX_SPECIAL = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
    "≥": r"$\geq$", "≤": r"$\leq$", "|": r"$|$", "<": r"\textless{}", ">": r"\textgreater{}",
    "−": "-", "—": "---", "–": "--", "×": r"$\times$", "√": r"$\surd$",
}


def tex_escape(s: str) -> str:
    """Escape text for LaTeX (text mode)."""
    return "".join(_TEX_SPECIAL.get(c, c) for c in s)


def _tex_number(text: str) -> str:
    m = re.fullmatch(r"(-?[0-9.]+)e([-+])0*([0-9]+)", text)
    if m:
        sign = "-" if m.group(2) == "-" else ""
        return f"${m.group(1)}\\times 10^{{{sign}{m.group(3)}}}$"
    return tex_escape(text)


# --- pandas views ---------------------------------------------------------------------------

TIDY_COLUMNS = {
    "scenario": "string", "controller": "string", "status": "string",
    "diverged_at_s": "float64", "agent": "int64", "axis": "string", "metric": "string",
    "value": "float64", "unit": "string", "settled": "bool", "best": "bool",
}
"""Columns of the tidy table and their pandas dtypes: one row per (scenario, controller, agent,
axis, metric). ``value`` is NaN where the wide views print a marker (did not settle, n/a, a
diverged run); ``settled`` says whether that agent's error on that axis settled (the same on
the rows of every metric); ``best`` marks the lowest value of the column among finished runs."""


def tidy_frame(tables: Mapping[str, Table], scenario: str = "") -> pd.DataFrame:
    """The tables of one comparison as one tidy :class:`pandas.DataFrame` (:data:`TIDY_COLUMNS`).

    Parameters
    ----------
    tables : mapping
        Kind → :class:`Table` (:func:`tables_for`); a ``settling_time`` table gives the
        ``settled`` flags (all False without it).
    scenario : str
        Value of the ``scenario`` column.
    """
    settling = tables.get("settling_time")
    records = []
    for table in tables.values():
        best = table.best()
        for i, r in enumerate(table.rows):
            s_row = next((x for x in settling.rows if x.controller == r.controller), None) \
                if settling is not None else None
            t_div = divergence_time({"status": r.status, "message": r.message})
            for k, (agent, axis) in enumerate(table.agents_axes):
                v = r.values[k] if r.ok else None
                settled = bool(r.ok and s_row is not None and s_row.values[k] is not None)
                records.append((scenario, r.controller, r.status,
                                math.nan if r.ok or t_div is None else t_div, int(agent), axis,
                                table.kind, math.nan if v is None else v, table.unit, settled,
                                i in best[k]))
    return pd.DataFrame.from_records(records, columns=list(TIDY_COLUMNS)).astype(TIDY_COLUMNS)


def wide_frame(table: Table) -> pd.DataFrame:
    """Numeric wide view: index ``controller``, a ``status`` column, then one float column per
    agent and axis (``e_x1, e_y1, …``), NaN where a marker would be printed."""
    tidy = tidy_frame({table.kind: table})
    tidy["column"] = "e_" + tidy["axis"] + tidy["agent"].astype(str)
    wide = tidy.pivot(index="controller", columns="column", values="value")
    wide = wide.reindex(index=[r.controller for r in table.rows], columns=list(table.columns))
    wide.insert(0, "status", [_row_status(r) for r in table.rows])
    wide.columns.name = None
    return wide


def _display(table: Table, missing_settling: str, number: Callable[[str], str],
             bold: Callable[[str], str]) -> list[list[str]]:
    """Per row, the cell texts of the value columns: formatted, best in ``bold``, markers."""
    best = table.best()
    cells = []
    for i, r in enumerate(table.rows):
        row = []
        for k in range(len(table.columns)):
            text = _cell(table, r, k, missing_settling)
            shown = number(text) if r.ok and r.values[k] is not None else text
            row.append(bold(shown) if i in best[k] else shown)
        cells.append(row)
    return cells


def to_csv(table: Table) -> str:
    """CSV of :func:`wide_frame`: ``controller,status,e_x1,…``, empty cells where a value is
    missing (did not settle, n/a, diverged: the ``status`` column says which run diverged)."""
    return wide_frame(table).to_csv(na_rep="", lineterminator="\n")


def to_markdown(table: Table) -> str:
    """A Markdown pipe table (pandas/tabulate) of the wide view; best values bold, notes below."""
    cells = _display(table, NOT_SETTLED, _md_escape, lambda x: f"**{x}**")
    frame = pd.DataFrame(
        [[_md_escape(r.controller), _md_escape(_row_status(r)), *c]
         for r, c in zip(table.rows, cells, strict=True)],
        columns=["controller", "status", *(_md_escape(c) for c in table.columns)])
    body = frame.to_markdown(index=False, disable_numparse=True,
                             colalign=["left", "left"] + ["right"] * len(table.columns))
    lines = [f"**{_md_escape(table.title)}**", "", body, "",
             "Bold: the lowest value of the column (among the runs that finished)."]
    lines += [_md_escape(n) for n in table.notes]
    return "\n".join(lines) + "\n"


def to_latex(table: Table, label: str | None = None) -> str:
    """A floating booktabs ``table`` (pandas Styler) with caption, label and units.

    Rows are (controller, agent), columns the axes x, y, z, so that any number of agents fits a
    portrait page; best values in ``\\textbf``; "n.s." (did not settle), "n/a" and a diverged
    run's "--" are explained in the notes below the tabular. Needs ``\\usepackage{booktabs}``.
    """
    cells = _display(table, NOT_SETTLED_TEX, _tex_number, lambda x: f"\\textbf{{{x}}}")
    agents = list(dict.fromkeys(a for a, _ in table.agents_axes))
    axes = list(dict.fromkeys(ax for _, ax in table.agents_axes))
    where = {aa: k for k, aa in enumerate(table.agents_axes)}
    data = []
    for r, row in zip(table.rows, cells, strict=True):
        for n, a in enumerate(agents):
            data.append([tex_escape(r.controller) if n == 0 else "", tex_escape(a)]
                        + [row[where[(a, ax)]].replace(DIVERGED, "--") if (a, ax) in where
                           else "" for ax in axes])
    unit = f"[{tex_escape(table.unit)}]"
    frame = pd.DataFrame(data, columns=["Controller", "Agent",
                                        *(f"$e_{{{tex_escape(ax)}}}$ {unit}" for ax in axes)])
    tex = frame.style.hide(axis="index").to_latex(
        caption=tex_escape(table.title), label=f"tab:{label or table.kind.replace('_', '-')}",
        hrules=True, position="htbp", position_float="centering",
        column_format="ll" + "r" * len(axes))
    notes = ["Bold: the lowest value of the column (among the runs that finished)."]
    notes += list(table.notes)
    if not all(r.ok for r in table.rows):
        notes.append("--: not shown (diverged run).")
    note_tex = ("\\par\\smallskip{\\footnotesize " + " ".join(tex_escape(n) for n in notes)
                + "\\par}\n")
    return tex.replace("\\end{table}", note_tex + "\\end{table}")


def to_html(table: Table, *, caption: bool = True) -> str:
    """An HTML ``<table>`` (class ``results``); best values in ``<strong>`` (class ``best``).

    A diverged run's row spans the value columns with its status; notes follow in a ``<p>``.
    """
    esc = html.escape
    best = table.best()
    n = len(table.columns)
    out = ['<table class="results">']
    if caption:
        out.append(f"<caption>{esc(table.title)}</caption>")
    out.append("<thead><tr><th>controller</th><th>status</th>"
               + "".join(f"<th>{esc(c)}</th>" for c in table.columns) + "</tr></thead><tbody>")
    for i, r in enumerate(table.rows):
        status = esc(_row_status(r))
        if not r.ok:
            out.append(f'<tr class="diverged"><th>{esc(r.controller)}</th>'
                       f'<td class="marker">{status}</td>'
                       f'<td class="marker" colspan="{n}">{esc(r.message or DIVERGED)}'
                       "</td></tr>")
            continue
        cells = []
        for k in range(n):
            text = esc(_cell(table, r, k, NOT_SETTLED))
            if i in best[k]:
                cells.append(f'<td class="best"><strong>{text}</strong></td>')
            elif r.values[k] is None:
                cells.append(f'<td class="marker">{text}</td>')
            else:
                cells.append(f"<td>{text}</td>")
        out.append(f"<tr><th>{esc(r.controller)}</th><td>{status}</td>{''.join(cells)}</tr>")
    out.append("</tbody></table>")
    notes = ["Bold: the lowest value of the column (among the runs that finished)."]
    notes += list(table.notes)
    out.append('<p class="note">' + "<br>".join(esc(x) for x in notes) + "</p>")
    return "\n".join(out)


def write_table(table: Table, out_dir: str | Path, stem: str | None = None) -> list[Path]:
    """Write ``<stem>.csv``, ``<stem>.md`` and ``<stem>.tex`` atomically (stem: the kind)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = stem or table.kind
    return [
        write_text(to_csv(table), out / f"{stem}.csv"),
        write_text(to_markdown(table), out / f"{stem}.md"),
        write_text(to_latex(table, label=stem.replace("_", "-")), out / f"{stem}.tex"),
    ]


def write_tidy(frame: pd.DataFrame, out_dir: str | Path, stem: str = "tables") -> list[Path]:
    """Write a tidy frame as ``<stem>.csv`` and ``<stem>.parquet`` atomically."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv = write_text(frame.to_csv(index=False, lineterminator="\n"), out / f"{stem}.csv")
    with atomic_path(out / f"{stem}.parquet") as tmp:
        frame.to_parquet(tmp, engine="pyarrow", index=False)
    return [csv, out / f"{stem}.parquet"]


def read_tidy(path: str | Path) -> pd.DataFrame:
    """A tidy table written by :func:`write_tidy` (CSV or Parquet) with the dtypes of
    :data:`TIDY_COLUMNS`."""
    path = Path(path)
    if path.suffix == ".parquet":
        return pd.read_parquet(path).astype(TIDY_COLUMNS)
    return pd.read_csv(path, keep_default_na=False, na_values={"value": [""],
                                                              "diverged_at_s": [""]}
                       ).astype(TIDY_COLUMNS)


def tables_for(metrics: Mapping[str, Mapping[str, Any]], scenario: str = "") -> dict[str, Table]:
    """The three tables of a comparison: settling time, RMSE whole run, RMSE after transient."""
    suffix = f" — {scenario}" if scenario else ""
    st = settling_table(metrics)
    rm = rmse_table(metrics)
    ra = rmse_table(metrics, after_transient=True)
    return {
        "settling_time": _retitle(st, st.title + suffix),
        "rmse": _retitle(rm, rm.title + suffix),
        "rmse_after_transient": _retitle(ra, ra.title + suffix),
    }


def lost_column_text(w, table: Table, label: str = "", reference: str | None = None) -> str:
    """"column: winner value vs <label><reference value>" for a column the reference loses.

    ``reference`` replaces the reference's value (e.g. its run status); by default it is the
    value, or why there is none.
    """
    if reference is None:
        reference = (_fmt(w.reference_value, table.digits) if w.reference_value is not None
                     else NOT_SETTLED if table.kind == "settling_time" else NOT_AVAILABLE)
    return (f"{w.column}: {', '.join(w.best)} {_fmt(w.best_value, table.digits)} "
            f"vs {label}{reference}")


def _retitle(table: Table, title: str) -> Table:
    from dataclasses import replace

    return replace(table, title=title)


def baseline_wins_text(tables: Mapping[str, Table], reference: str = "abrinftsmc") -> list[str]:
    """Plain sentences: per table, the columns where a controller other than ``reference`` wins."""
    lines = []
    for table in tables.values():
        lost = [w for w in wins(table, reference) if not w.reference_wins]
        if not lost:
            continue
        ref_row = next((r for r in table.rows if r.controller == reference), None)
        missing = ("absent" if ref_row is None else None if ref_row.ok
                   else _row_status(ref_row))
        parts = [lost_column_text(w, table, f"{reference} ", missing) for w in lost]
        lines.append(f"{table.title}: a baseline wins in {len(lost)} of {len(table.columns)} "
                     f"columns ({'; '.join(parts)}).")
    return lines

