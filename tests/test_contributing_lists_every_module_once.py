"""CONTRIBUTING.md's layout names every module of the package, and none that is gone."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_layout_lists_each_module_of_the_tree_exactly_once():
    text = (ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8")
    listed = re.findall(r"^- `([\w/]+\.py)` — \S", text, re.MULTILINE)
    package = ROOT / "src" / "funicular"
    modules = sorted(str(p.relative_to(package)) for p in package.rglob("*.py"))
    assert sorted(set(listed)) == sorted(listed), "a module is listed twice"
    assert sorted(listed) == modules
