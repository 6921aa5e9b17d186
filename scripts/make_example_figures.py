"""Make the figures of docs/examples.md: run every example and copy its PNGs.

Usage (from the repository root)::

    python scripts/make_example_figures.py [OUTPUT_DIR]

OUTPUT_DIR defaults to docs/figures. Each figure is named
``<example>[-<variant>]-<figure>.png``; the command that makes the same files
is printed beside each one.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

from funicular.cli import main

RUNS = [
    ("chain-40", []),
    ("catenary-7", []),
    ("chains", []),
    ("three-bar", []),
    ("cone-dome", []),
    ("cone-dome", ["--shape", "cone"]),
    ("grid-25", ["--plot-convergence"]),
    ("grid-25", ["--stiffness", "100"]),
    ("cathedral", ["--longitudinal", "true", "--towers", "true"]),
    ("gridshell", []),
]


def _variant(args: list[str]) -> str:
    words = [a.lstrip("-") for a in args if a != "--plot-convergence" and a != "true"]
    return "-".join(words)


def main_script(output: Path) -> int:
    output.mkdir(parents=True, exist_ok=True)
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in RUNS:
            out = Path(tmp) / (name + _variant(args))
            command = ["run", name, *args, "-o", str(out)]
            print("funicular " + " ".join(command[:-2]), flush=True)
            code = main(command)
            if code != 0:
                print(f"  exit code {code}", flush=True)
                failures += 1
            stem = name + (f"-{_variant(args)}" if _variant(args) else "")
            for png in sorted(out.glob("*.png")):
                target = output / f"{stem}-{png.name}"
                shutil.copyfile(png, target)
                print(f"  -> {target}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main_script(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/figures")))
