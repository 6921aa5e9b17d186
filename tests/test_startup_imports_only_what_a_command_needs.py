"""Start-up: ``import funicular`` and the command line import only what they use.

Each check runs a fresh interpreter and reads its ``sys.modules`` (and, for MKL, which
has no Python module, whether its library was looked for and whether the process maps
it): what a process loads is what it waits for before any work. The command list stays
automatic: ``funicular --help`` names every module of :mod:`funicular.commands`. The
sparse back ends load their library only when one is chosen, and only that one.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from funicular import ModelBuilder
from funicular.cli import build_parser, command_modules
from funicular.io.model_file import write_model
from funicular.linalg import BACKENDS, available_backends, default_backend

SRC = str(Path(__file__).resolve().parents[1] / "src")
HEAVY = ("matplotlib", "scipy.spatial", "viser", "dask")


REPORT = """
import json, os, sys
probes = {"pardiso": ("funicular.linalg.pardiso", "_library"),
          "cholmod": ("funicular.linalg.cholmod", "_cholmod")}
probed = sorted(name for name, (module, probe) in probes.items()
                if module in sys.modules
                and getattr(sys.modules[module], probe).cache_info().currsize)
maps = "/proc/self/maps"
mapped = os.path.exists(maps) and "libmkl" in open(maps).read()
print(json.dumps({"modules": sorted(sys.modules), "probed": probed, "mkl": mapped}))
"""


def loaded_after(code: str) -> dict:
    """What a fresh interpreter holds after running ``code``.

    ``modules``: its ``sys.modules``; ``probed``: the back ends whose library was looked
    for; ``mkl``: whether MKL's library is mapped into the process (Linux tells).
    """
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run(
        [sys.executable, "-c", f"{code}\n{REPORT}"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    found = json.loads(proc.stdout.strip().splitlines()[-1])
    found["modules"] = set(found["modules"])
    return found


def modules_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code``."""
    return loaded_after(code)["modules"]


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


def one_spring_solve(tmp_path: Path, *options: str) -> tuple[str, Path]:
    """Code that runs ``funicular solve`` of a one-spring model file, and its result file."""
    builder = ModelBuilder()
    a = builder.add_particle([0, 0, 0], fixed=True)
    b = builder.add_particle([1, 0, 0])
    builder.add_spring(a, b, stiffness=100.0)
    path, out = tmp_path / "one.json", tmp_path / "r.json"
    write_model(path, builder.build())
    argv = ["solve", str(path), "-o", str(out), *options]
    code = (
        "import contextlib, io\nfrom funicular.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main({argv!r}) == 0"
    )
    return code, out


def test_solving_one_spring_imports_only_the_solve_command(tmp_path):
    code, out = one_spring_solve(tmp_path)
    modules = modules_after(code)
    assert out.exists()
    assert under(modules, "funicular.commands") == [
        "funicular.commands",
        "funicular.commands._common",
        "funicular.commands.solve",
    ]
    for heavy in (*HEAVY, "scipy.sparse.linalg", "scipy.sparse.csgraph", "scipy.linalg"):
        assert under(modules, heavy) == [], heavy
    # a model file needs no built-in example
    assert under(modules, "funicular.examples") == []


def test_importing_the_linear_algebra_looks_for_no_back_end_library():
    floor = loaded_after("import numpy, scipy.sparse")
    found = loaded_after(
        "import funicular.linalg, funicular.solvers.static\n"
        "from funicular.cli import build_parser\nbuild_parser(only='solve')"
    )
    assert found["probed"] == []
    assert under(found["modules"], "sksparse") == []
    assert found["mkl"] == floor["mkl"]


def test_the_default_back_end_loads_no_library_of_the_back_ends_after_it(tmp_path):
    code, out = one_spring_solve(tmp_path)
    found = loaded_after(code)
    assert out.exists()
    # asked best first, up to the first that works: PARDISO where MKL is installed
    asked = sorted(b for b in BACKENDS[: BACKENDS.index(default_backend()) + 1] if b != "superlu")
    assert found["probed"] == asked
    assert bool(under(found["modules"], "sksparse")) == ("cholmod" in asked)


@pytest.mark.parametrize("backend", available_backends())
def test_a_chosen_back_end_loads_only_its_own_library(tmp_path, backend):
    floor = loaded_after("import numpy, scipy.sparse")
    code, out = one_spring_solve(tmp_path, "--backend", backend)
    found = loaded_after(code)
    assert out.exists()
    assert found["probed"] == ([] if backend == "superlu" else [backend])
    assert bool(under(found["modules"], "sksparse")) == (backend == "cholmod")
    on_linux = os.path.exists("/proc/self/maps")  # where the process's mappings can be read
    assert found["mkl"] == (floor["mkl"] or (backend == "pardiso" and on_linux))


def test_the_old_availability_constants_agree_with_available_backends():
    from funicular.linalg import cholmod, pardiso, superlu

    modules = {"pardiso": pardiso, "cholmod": cholmod, "superlu": superlu}
    assert [name for name in BACKENDS if modules[name].AVAILABLE] == available_backends()
    assert available_backends()[0] == default_backend() and "superlu" in available_backends()
    with pytest.raises(AttributeError, match="has no attribute 'AVAILABLY'"):
        _ = pardiso.AVAILABLY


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
