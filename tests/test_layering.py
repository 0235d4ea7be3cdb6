"""The core does not depend on the study wing (``quadswarm.study``)."""

import ast
import subprocess
import sys
from pathlib import Path

import quadswarm

PACKAGE = Path(quadswarm.__file__).parent
CORE = ("vehicle", "graph", "controllers", "simulator", "wind", "disturbances", "metrics",
        "config", "results", "plotting", "api", "trajectory", "smc")


def _imported_modules(path: Path) -> set[str]:
    """Absolute names of every module that ``path`` imports (lazy imports included)."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    package = parts[:-1] if parts[-1] != "__init__" else parts[:-1]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = list(package[: len(package) - node.level + 1]) if node.level else []
            module = ".".join([*base, *(node.module.split(".") if node.module else [])])
            names.add(module)
            names |= {f"{module}.{a.name}" for a in node.names}
    return names


def test_no_core_module_imports_the_study():
    files = [p for p in PACKAGE.rglob("*.py")
             if p.relative_to(PACKAGE).parts[0].removesuffix(".py") in CORE]
    assert len(files) >= len(CORE)
    offenders = {str(p.relative_to(PACKAGE)): sorted(m for m in _imported_modules(p)
                                                      if m.startswith("quadswarm.study"))
                 for p in files}
    assert not {k: v for k, v in offenders.items() if v}


def test_the_scan_sees_a_study_import(tmp_path):
    probe = PACKAGE / "study" / "reproduce.py"  # a study module that imports its siblings
    assert "quadswarm.study.compare" in _imported_modules(probe)


def test_importing_and_running_the_core_loads_no_study_module():
    code = ("import sys, quadswarm as qs\n"
            + "".join(f"import quadswarm.{m}\n" for m in CORE)
            + "r = qs.run('paper-s1', duration_s=0.05)\n"
            "print(sorted(m for m in sys.modules if m.startswith('quadswarm.study')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
