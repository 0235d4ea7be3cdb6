"""report.html: one self-contained file with the tables, figures and provenance."""

import re

import pytest

from quadswarm.config import load_scenario
from quadswarm.study import compare
from quadswarm.study.report import markdown_to_html, write_report


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("rep")
    sc = load_scenario("paper-s1").with_changes(duration_s=2)
    c = compare(sc, ["abrinftsmc", "abrinftsmc-literal"], root / "s1", plots=True,
                animation=True)
    doc = root / "baselines.md"
    doc.write_text("# Baselines\n\nReconstructed <b>by hand</b>.\n\n- PCFSMC\n- DRFC\n")
    path = write_report([c], root / "report.html", command_line="pytest report",
                        baselines_doc=doc)
    return path, path.read_text(encoding="utf-8"), c


def test_single_file_with_embedded_images(report):
    path, html, c = report
    assert path.is_file() and path.name == "report.html"
    srcs = re.findall(r"<img\b[^>]*\bsrc=\"([^\"]*)\"", html)
    histories = sum(len(f) for f in c.run_figures.values())  # 4 per run, wind for the first
    assert histories in (2 * 4, 2 * 4 + 1)
    # comparison figures, animation, run histories (+ images of the embedded docs)
    assert html.count("<figure") == 4 + 1 + histories <= len(srcs)
    assert html.count('class="thumb"') == histories == html.count('type="checkbox"')
    assert all(s.startswith(("data:image/png;base64,", "data:image/gif;base64,")) for s in srcs)
    assert any(s.startswith("data:image/gif;base64,") for s in srcs)  # the animation


def test_no_external_references(report):
    _, html, _ = report
    for attr in re.findall(r"\b(?:src|href|action|poster)=\"([^\"]*)\"", html):
        assert attr.startswith(("data:", "#")), attr
    assert not re.search(r"(?:src|href)\s*=\s*['\"]?\s*(?:https?:)?//", html)
    assert "<script" not in html and "<link" not in html and "@import" not in html
    assert "url(" not in html


def test_tables_markers_and_provenance(report):
    _, html, c = report
    assert html.count('<table class="results">') == 3
    assert "diverged at t = 1." in html  # the literal reading's row and status
    assert "did not settle" in html  # 2 s is shorter than the settling time
    assert "n/a" in html  # no samples after the 20 s transient
    for text in ("Provenance", "numpy", "numba", "pytest report", "quadswarm",
                 "scenario_yaml", "duration_s: 2.0", "ABRINFTSMCOptions",
                 "sig_epsilon_position", "attitude_filter_omega_rad_s"):
        assert text in html, text
    assert not re.search(r"\bnan\b", re.sub(r"data:[^\"]+", "", html), re.I)


def test_baselines_doc_rendered_escaped(report):
    _, html, _ = report
    assert "<h3>Baselines</h3>" in html
    assert "&lt;b&gt;by hand&lt;/b&gt;" in html and "<b>by hand</b>" not in html
    assert "<li>PCFSMC</li>" in html


def test_markdown_with_maths_rendered_by_markdown_it():
    md = ("## Title `x<y`\n\nSome **bold** and *it* text\ncontinued.\n\n1. one\n2. two\n\n"
          "```python\nif a < b:\n    pass\n```\n\n| a | b |\n|---|---|\n| `c\\|d` | <i> |\n\n"
          "See [the docs](https://example.org/x). Inline $e_1 = \\sum_j a_{ij}$ and\n\n"
          "$$\\dot{\\hat k}_1 = \\gamma_1 |s|^2$$\n")
    h = markdown_to_html(md)
    assert "<h2>Title <code>x&lt;y</code></h2>" in h
    assert "<p>Some <strong>bold</strong> and <em>it</em> text\ncontinued.</p>" in h
    assert "<ol>\n<li>one</li>\n<li>two</li>\n</ol>" in h
    assert '<pre><code class="language-python">if a &lt; b:\n    pass\n</code></pre>' in h
    assert "<td><code>c|d</code></td>" in h and "<td>&lt;i&gt;</td>" in h
    assert "href" not in h and "the docs (https://example.org/x)" in h
    assert '<math xmlns="http://www.w3.org/1998/Math/MathML" display="inline">' in h
    assert '<math xmlns="http://www.w3.org/1998/Math/MathML" display="block">' in h
    assert "<msub><mi>a</mi>" in h and "$" not in h
    assert markdown_to_html("# A", heading_offset=2) == "<h3>A</h3>"


def test_report_renders_the_docs_maths_as_mathml(report):
    _, html, _ = report
    assert html.count("<math ") > 5  # docs/abrinftsmc.md's equation table
    assert "\\sum" not in html
