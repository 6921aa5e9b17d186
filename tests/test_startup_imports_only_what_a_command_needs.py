"""Start-up: ``import funicular`` and the command line import only what they use.

Each check runs a fresh interpreter and reads its ``sys.modules``: what a process
imports is what it waits for before any work. The command list stays automatic:
``funicular --help`` names every module of :mod:`funicular.commands`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from funicular import Model
from funicular.cli import build_parser, command_modules

SRC = str(Path(__file__).resolve().parents[1] / "src")
HEAVY = ("matplotlib", "scipy.spatial", "viser", "dask")


def modules_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code``."""
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    script = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
    )
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def under(modules: set[str], prefix: str) -> list[str]:
    return sorted(m for m in modules if m == prefix or m.startswith(prefix + "."))


def test_import_funicular_leaves_plotting_geometry_viewer_and_dask_alone():
    modules = modules_after("import funicular")
    for heavy in HEAVY:
        assert under(modules, heavy) == [], heavy


def test_help_lists_every_command_and_imports_none_of_them():
    names = {module.NAME for module in command_modules()}
    code = (
        "import contextlib, io\nfrom funicular.cli import main\nout = io.StringIO()\n"
        "with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):\n"
        "    main(['--help'])\nprint(out.getvalue())"
    )
    env = {**os.environ, "PYTHONPATH": SRC}
    help_text = subprocess.run(
        [sys.executable, "-m", "funicular", "--help"], capture_output=True, text=True, env=env
    ).stdout
    for name in names:
        assert f"\n    {name} " in help_text or f"\n    {name}\n" in help_text, name
    modules = modules_after(code)
    commands = [m for m in under(modules, "funicular.commands") if m != "funicular.commands"]
    assert commands == []
    for heavy in (*HEAVY, "numpy", "scipy"):  # listing the commands needs no numerics
        assert under(modules, heavy) == [], heavy


def test_import_funicular_loads_no_numerics_until_a_name_is_used():
    modules = modules_after("import funicular")
    assert under(modules, "numpy") == [] and under(modules, "scipy") == []
    used = modules_after("import funicular\nmodel_class = funicular.Model")
    assert "funicular.model" in used and under(used, "numpy")


def test_solving_one_spring_imports_only_the_solve_command(tmp_path):
    model = Model()
    a = model.add_particle([0, 0, 0], fixed=True)
    b = model.add_particle([1, 0, 0])
    model.add_spring(a, b, stiffness=100.0)
    path, out = tmp_path / "one.json", tmp_path / "r.json"
    model.to_file(path)
    code = (
        "import contextlib, io\nfrom funicular.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['solve', {str(path)!r}, '-o', {str(out)!r}]) == 0"
    )
    modules = modules_after(code)
    assert out.exists()
    assert under(modules, "funicular.commands") == [
        "funicular.commands",
        "funicular.commands._common",
        "funicular.commands.solve",
    ]
    for heavy in (*HEAVY, "scipy.sparse.linalg", "scipy.sparse.csgraph", "scipy.linalg"):
        assert under(modules, heavy) == [], heavy


def test_the_full_parser_still_knows_every_commands_options():
    parser = build_parser()
    for module in command_modules():
        sub = parser._subparsers._group_actions[0].choices[module.NAME]
        assert sub.get_default("_run") is module.run
    args = parser.parse_args(["solve", "grid-25", "--tolerance", "1e-6"])
    assert args.tolerance == pytest.approx(1e-6)


def test_a_command_named_before_its_options_gets_them_from_its_own_module():
    parser = build_parser(only="solve")
    args = parser.parse_args(["solve", "grid-25", "--max-iterations", "7"])
    assert args.max_iterations == 7
    with pytest.raises(SystemExit):
        build_parser(only="solve").parse_args(["run", "grid-25", "--max-iterations", "7"])
