"""Comparison tables on hand-made metrics: exact CSV, markers, best values, LaTeX shape."""

import math
import re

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
        "abrinftsmc,ok,2.48,2.5,2.53,1,did not settle,3\n"
        "my_ctrl,ok,5,did not settle,1.25,4,7.5,3\n"
        "lit,diverged at t = 1.598 s,diverged,diverged,diverged,diverged,diverged,diverged\n"
    )


def test_rmse_csv_is_exact(tables):
    assert T.to_csv(tables["rmse"]) == (
        "controller,status,e_x1,e_y1,e_z1,e_x2,e_y2,e_z2\n"
        "abrinftsmc,ok,0.5,0.25,1.2e-05,0.125,2,0.3\n"
        "my_ctrl,ok,0.75,0.2,0.5,0.25,1.5,0.3\n"
        "lit,diverged at t = 1.598 s,diverged,diverged,diverged,diverged,diverged,diverged\n"
    )
    after = T.to_csv(tables["rmse_after_transient"])
    assert "abrinftsmc,ok,0.002,0.001,0.003,0.004,n/a,0.005\n" in after
    assert "my_ctrl,ok,0.01,n/a,0.02,0.03,0.04,0.05\n" in after  # NaN in → marker out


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
    md = T.to_markdown(tables["settling_time"])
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
    assert tex.count(r"\begin{tabular}") == 1 and tex.rstrip().endswith(r"\end{tabular}")
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex
    assert _balanced(tex)
    assert "my\\_ctrl" in tex and "my_ctrl" not in tex.replace("my\\_ctrl", "")
    assert r"lit & \multicolumn{6}{c}{diverged at $t = 1.598$~s} \\" in tex
    # every non-comment row has the right number of cells
    for line in tex.splitlines():
        if line.endswith(r"\\") and "multicolumn" not in line:
            assert len(re.split(r"(?<!\\)&", line)) == 7, line
    # math mode is closed in every line
    for line in tex.splitlines():
        assert len(re.findall(r"(?<!\\)\$", line)) % 2 == 0, line


def test_latex_markers_and_bold(tables):
    st = T.to_latex(tables["settling_time"])
    assert r"\textbf{2.48}" in st and "n.s." in st and "did not settle" in st  # note explains
    rm = T.to_latex(tables["rmse"])
    assert r"\textbf{$1.20\times 10^{-5}$}" in rm


def test_no_nan_anywhere(tables):
    for table in tables.values():
        for text in (T.to_csv(table), T.to_markdown(table), T.to_latex(table),
                     T.to_html(table)):
            assert "nan" not in text.lower()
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
