"""The README's Python blocks run as written and print what the README says they print.

The blocks run in order, in one namespace, in a scratch folder. The comment lines right
after a ``print(...)`` line are that print's output, to the digit: what a block prints
must be exactly those comments, in order.
"""

import contextlib
import io
import re
from pathlib import Path

import numpy as np

from funicular.io.model_file import model_document, read_model

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def documented_output(block: str) -> str:
    """The comment lines that follow each ``print`` call, less their ``# ``."""
    shown, after_print = [], False
    for line in block.splitlines():
        if after_print and line.startswith("#"):
            shown.append(line.removeprefix("#").removeprefix(" ") + "\n")
            continue
        after_print = line.startswith("print(")
    return "".join(shown)


def test_every_main_use_has_an_example_that_shows_its_output():
    assert len(BLOCKS) == 8
    for block in BLOCKS:
        assert documented_output(block).count("\n") >= block.count("\nprint(") >= 1


def test_every_python_block_prints_what_the_readme_shows(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    with np.printoptions(precision=8, suppress=False, linewidth=75, legacy=False):
        for number, block in enumerate(BLOCKS):
            printed = io.StringIO()
            with contextlib.redirect_stdout(printed):
                exec(compile(block, f"README.md, Python block {number + 1}", "exec"), namespace)
            assert printed.getvalue() == documented_output(block), f"block {number + 1}"
    # what the examples wrote: the model file (the model itself unchanged by the
    # examples after it) and the exports
    again = read_model(tmp_path / "two-masses.json")
    assert model_document(again) == model_document(namespace["model"])
    names = {"two-masses.json", "hanging.obj", "standing.csv", "standing-particles.csv"}
    assert names <= {p.name for p in tmp_path.iterdir()}
