"""Comparison tables on hand-made metrics: exact CSV, markers, best values, LaTeX shape."""

import math
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from quadswarm.study import tables as T

DIVERGED_MSG = ("diverged at t = 1.5980 s: agent 3: tilt beyond the limit; history kept up "
                "to t = 1.5900 s")


def _metrics(status, settling, rmse, after, message="completed 100 s"):
    return {
        "status": status, "message": message, "transient_s": 20.0, "duration_s": 100.0,
        "settling_definition": "time into a 2.5 % band", "settling_time_s": settling,
        "rmse_m": rmse, "rmse_after_transient_m": after,
    }


def _agents(a, b):
    return {"1": dict(zip("xyz", a, strict=True)), "2": dict(zip("xyz", b, strict=True))}


METRICS = {
    "abrinftsmc": _metrics(
        "ok", _agents((2.48, 2.5, 2.53), (1.0, None, 3.0)),
        _agents((0.5, 0.25, 1.2e-5), (0.125, 2.0, 0.3)),
        _agents((0.002, 0.001, 0.003), (0.004, None, 0.005))),
    "my_ctrl": _metrics(
        "ok", _agents((5.0, None, 1.25), (4.0, 7.5, 3.0)),
        _agents((0.75, 0.2, 0.5), (0.25, 1.5, 0.3)),
        _agents((0.01, float("nan"), 0.02), (0.03, 0.04, 0.05))),
    "lit": _metrics(
        "diverged", _agents((None,) * 3, (None,) * 3), _agents((9.0,) * 3, (9.0,) * 3),
        _agents((None,) * 3, (None,) * 3), message=DIVERGED_MSG),
}


@pytest.fixture(scope="module")
def tables():
    return T.tables_for(METRICS, "hand_made")


def test_columns_and_rows(tables):
    st = tables["settling_time"]
    assert st.columns == ("e_x1", "e_y1", "e_z1", "e_x2", "e_y2", "e_z2")
    assert [r.controller for r in st.rows] == ["abrinftsmc", "my_ctrl", "lit"]
    assert T.divergence_time(METRICS["lit"]) == pytest.approx(1.598)
    assert T.status_text(METRICS["lit"]) == "diverged at t = 1.598 s"


def test_settling_csv_is_exact(tables):
    assert T.to_csv(tables["settling_time"]) == (
        "controller,status,e_x1,e_y1,e_z1,e_x2,e_y2,e_z2\n"
        "abrinftsmc,ok,2.48,2.5,2.53,1.0,,3.0\n"
        "my_ctrl,ok,5.0,,1.25,4.0,7.5,3.0\n"
        "lit,diverged at t = 1.598 s,,,,,,\n"
    )


def test_rmse_csv_is_exact(tables):
    assert T.to_csv(tables["rmse"]) == (
        "controller,status,e_x1,e_y1,e_z1,e_x2,e_y2,e_z2\n"
        "abrinftsmc,ok,0.5,0.25,1.2e-05,0.125,2.0,0.3\n"
        "my_ctrl,ok,0.75,0.2,0.5,0.25,1.5,0.3\n"
        "lit,diverged at t = 1.598 s,,,,,,\n"
    )
    after = T.to_csv(tables["rmse_after_transient"])
    assert "abrinftsmc,ok,0.002,0.001,0.003,0.004,,0.005\n" in after
    assert "my_ctrl,ok,0.01,,0.02,0.03,0.04,0.05\n" in after  # NaN in → empty cell out


@pytest.mark.parametrize("kind", ["settling_time", "rmse", "rmse_after_transient"])
def test_wide_csv_reads_numeric(tables, kind, tmp_path):
    path = T.write_table(tables[kind], tmp_path)[0]
    df = pd.read_csv(path)
    assert list(df.columns[:2]) == ["controller", "status"]
    for col in df.columns[2:]:
        assert pd.api.types.is_float_dtype(df[col]), col
    assert df.loc[df.controller == "lit", df.columns[2:]].isna().all(axis=None)


def test_tidy_table_rows_dtypes_and_flags(tables, tmp_path):
    tidy = T.tidy_frame(tables, "hand_made")
    assert len(tidy) == 3 * 3 * 6  # metrics x controllers x (agent, axis)
    paths = T.write_tidy(tidy, tmp_path)
    assert [p.name for p in paths] == ["tables.csv", "tables.parquet"]
    plain = pd.read_csv(paths[0])
    for col in ("value", "diverged_at_s"):
        assert pd.api.types.is_float_dtype(plain[col]), col
    assert pd.api.types.is_integer_dtype(plain["agent"])
    assert pd.api.types.is_bool_dtype(plain["settled"]) and pd.api.types.is_bool_dtype(
        plain["best"])
    for back in (T.read_tidy(paths[0]), T.read_tidy(paths[1])):
        pd.testing.assert_frame_equal(back, tidy)
    row = tidy.set_index(["controller", "metric", "agent", "axis"])
    assert row.loc[("abrinftsmc", "settling_time", 2, "y")].pipe(
        lambda r: math.isnan(r.value) and not r.settled)
    assert row.loc[("abrinftsmc", "rmse", 2, "y")].pipe(lambda r: r.value == 2.0
                                                        and not r.settled)
    assert row.loc[("my_ctrl", "settling_time", 1, "z")].pipe(lambda r: r.best and r.settled)
    lit = tidy[tidy.controller == "lit"]
    assert lit.value.isna().all() and np.allclose(lit.diverged_at_s, 1.598)
    assert set(tidy.unit) == {"s", "m"}


def test_best_values(tables):
    st = tables["settling_time"]
    # "did not settle" loses against any value; ties are all best; diverged never competes
    assert st.best() == ({0}, {0}, {1}, {0}, {1}, {0, 1})
    lost = [w for w in T.wins(st, "abrinftsmc") if not w.reference_wins]
    assert [(w.column, w.best, w.reference_value) for w in lost] == [
        ("e_z1", ("my_ctrl",), 2.53), ("e_y2", ("my_ctrl",), None)]
    text = " ".join(T.baseline_wins_text(tables))
    assert "e_z1: my_ctrl 1.25 vs abrinftsmc 2.53" in text
    assert "e_y2: my_ctrl 7.50 vs abrinftsmc did not settle" in text
    # a column where only one finished run has a value is not marked
    after = tables["rmse_after_transient"].best()
    assert after[1] == frozenset() and after[4] == frozenset()
    assert after[0] == frozenset({0})


def test_markdown_bold_and_markers(tables):
    md = re.sub(r" +", " ", T.to_markdown(tables["settling_time"]))
    assert "| abrinftsmc | ok | **2.48** | **2.50** | 2.53 | **1.00** | did not settle | " \
           "**3.00** |" in md
    assert "| my\\_ctrl | ok | 5.00 | did not settle | **1.25** | 4.00 | **7.50** | **3.00** |" \
        in md
    assert "| lit | diverged at t = 1.598 s | diverged |" in md
    assert "did not settle" in md
    rm = T.to_markdown(tables["rmse"])
    assert "**1.20e-05**" in rm


def _balanced(tex):
    depth = 0
    for m in re.finditer(r"(?<!\\)[{}]", tex):
        depth += 1 if m.group() == "{" else -1
        if depth < 0:
            return False
    return depth == 0


@pytest.mark.parametrize("kind", ["settling_time", "rmse", "rmse_after_transient"])
def test_latex_looks_compilable(tables, kind):
    tex = T.to_latex(tables[kind])
    assert tex.startswith(r"\begin{table}") and tex.rstrip().endswith(r"\end{table}")
    assert tex.count(r"\begin{tabular}") == 1
    assert r"\caption{" in tex and r"\label{tab:" in tex
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex
    assert f"[{tables[kind].unit}]" in tex  # units in the column heads
    assert _balanced(tex)
    assert "my\\_ctrl" in tex and "my_ctrl" not in tex.replace("my\\_ctrl", "")
    # every row of the tabular has controller, agent and the three axes
    body = tex.split(r"\midrule")[1].split(r"\bottomrule")[0]
    rows = [line for line in body.splitlines() if line.endswith(r"\\")]
    assert len(rows) == 3 * 2
    for line in rows:
        assert len(re.split(r"(?<!\\)&", line)) == 5, line
    assert r"lit & 1 & -- & -- & -- \\" in tex
    for line in tex.splitlines():  # math mode is closed in every line
        assert len(re.findall(r"(?<!\\)\$", line)) % 2 == 0, line


def test_latex_markers_and_bold(tables):
    st = T.to_latex(tables["settling_time"])
    assert r"\textbf{2.48}" in st and "n.s." in st and "did not settle" in st  # note explains
    rm = T.to_latex(tables["rmse"])
    assert r"\textbf{$1.20\times 10^{-5}$}" in rm


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not installed")
def test_latex_compiles_in_a_portrait_article_without_overfull_boxes(tables, tmp_path):
    many = {f"controller_number_{k}": METRICS["abrinftsmc"] for k in range(3)} | METRICS
    body = "\n".join(T.to_latex(t) for t in [*tables.values(), T.settling_table(many)])
    (tmp_path / "t.tex").write_text(
        "\\documentclass{article}\n\\usepackage[T1]{fontenc}\n\\usepackage{booktabs}\n"
        "\\begin{document}\n" + body + "\n\\end{document}\n")
    r = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "t.tex"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    log = (tmp_path / "t.log").read_text(errors="replace")
    assert r.returncode == 0, log[-2000:]
    assert "Overfull" not in log and "Underfull \\hbox" not in log


def test_no_nan_anywhere(tables):
    for table in tables.values():
        for text in (T.to_csv(table), T.to_markdown(table), T.to_latex(table),
                     T.to_html(table)):
            assert "nan" not in text.lower().replace("hand_made", "")
            assert "none" not in text.lower()


def test_html_table(tables):
    h = T.to_html(tables["settling_time"])
    assert '<td class="best"><strong>2.48</strong></td>' in h
    assert '<td class="marker">did not settle</td>' in h
    assert 'colspan="6"' in h and "diverged at t = 1.598 s" in h


def test_write_table_files(tables, tmp_path):
    paths = T.write_table(tables["rmse"], tmp_path)
    assert [p.name for p in paths] == ["rmse.csv", "rmse.md", "rmse.tex"]
    assert paths[0].read_text() == T.to_csv(tables["rmse"])
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_format_value():
    assert T.format_value(2.5300000000000002) == "2.53"
    assert T.format_value(0.0014419) == "0.00144"
    assert T.format_value(123456.0) == "123456"
    assert T.format_value(3.2e-7) == "3.20e-07"
    assert T.format_value(0.0) == "0"
    assert T.format_value(None) == ""
    assert not math.isnan(float(T.format_value(1.0)))


def test_empty_metrics_raise():
    with pytest.raises(ValueError):
        T.settling_table({})
