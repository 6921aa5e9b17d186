"""Resuming from a damaged sweep folder: exit 0, 1 or 2, never a traceback; exit 2 writes nothing.

The journal (rows.jsonl) and the description (sweep.json) are files a crash, a
disk or a person may have changed. Resume drops the one thing an interruption
leaves (a torn last line) and refuses anything else that is not this sweep's,
naming the file and the line, before it writes a byte.
"""

import json
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from funicular.cli import main
from funicular.errors import ModelError
from funicular.sweep import plan_sweep, read_journal

ARGS = ["sweep", "chain-40", "--set", "n=4", "--vary", "gravity=5,10,15", "--chain", "2"]
ARGS += ["--format", "parquet"]
KEYS = ["variant", "gravity", "converged", "iterations", "load_path", "reason", "warm_start"]

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=4),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner),
    max_leaves=4,
)
mutations = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 10**6), st.integers(1, 255)),
    st.tuples(st.just("insert"), st.integers(0, 10**6), st.binary(min_size=1, max_size=6)),
    st.tuples(st.just("delete"), st.integers(0, 10**6), st.integers(1, 40)),
    st.tuples(st.just("value"), st.integers(0, 5), st.sampled_from(KEYS), json_values),
    st.tuples(st.just("drop"), st.integers(0, 5), st.sampled_from(KEYS), st.none()),
)


def mutate(data: bytes, how: tuple) -> bytes:
    kind, where, a = how[0], how[1], how[2]
    if kind == "flip":
        if not data:
            return data
        i = where % len(data)
        return data[:i] + bytes([data[i] ^ a]) + data[i + 1 :]
    if kind == "insert":
        i = where % (len(data) + 1)
        return data[:i] + a + data[i:]
    if kind == "delete":
        i = where % (len(data) + 1)
        return data[:i] + data[i + a :]
    lines = data.split(b"\n")
    i = where % len(lines)
    try:
        row = json.loads(lines[i])
    except ValueError:
        return data
    if not isinstance(row, dict):
        return data
    if kind == "value":
        row[a] = how[3]
    else:
        row.pop(a, None)
    lines[i] = json.dumps(row).encode()
    return b"\n".join(lines)


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "s"
    assert main([*ARGS, "-o", str(out)]) == 0
    return out


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def resume_damaged(finished: Path, name: str, damage, capsys) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "s"
        shutil.copytree(finished, folder)
        target = folder / name
        target.write_bytes(damage(target.read_bytes()))
        before = snapshot(folder)
        code = main([*ARGS, "-o", str(folder), "--resume"])  # any exception fails the test
        err = capsys.readouterr().err
        assert code in (0, 1, 2)
        if code == 2:
            assert err.startswith("funicular: error: "), err
            assert snapshot(folder) == before


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(changes=st.lists(mutations, min_size=1, max_size=3))
def test_a_mutated_journal_is_resumed_or_refused_never_a_traceback(finished, capsys, changes):
    def damage(data: bytes) -> bytes:
        for how in changes:
            data = mutate(data, how)
        return data

    resume_damaged(finished, "rows.jsonl", damage, capsys)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(changes=st.lists(mutations, min_size=1, max_size=2))
def test_a_mutated_sweep_description_is_refused_never_a_traceback(finished, capsys, changes):
    def damage(data: bytes) -> bytes:
        for how in changes:
            data = mutate(data, how)
        return data

    resume_damaged(finished, "sweep.json", damage, capsys)


def journal_error(finished: Path, capsys, text: bytes) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "s"
        shutil.copytree(finished, folder)
        (folder / "rows.jsonl").write_bytes(text)
        before = snapshot(folder)
        assert main([*ARGS, "-o", str(folder), "--resume"]) == 2
        assert snapshot(folder) == before
        return capsys.readouterr().err.strip().replace(str(folder), "S")


def test_each_kind_of_damage_is_named_with_its_line(finished, capsys):
    good = (finished / "rows.jsonl").read_bytes().split(b"\n")
    row = json.loads(good[1])
    prefix = "funicular: error: S/rows.jsonl line 2: "
    cases = [
        (
            b"\xff\xfe\n",
            "funicular: error: S/rows.jsonl line 1: not a row of a sweep journal (not UTF-8 text)",
        ),  # fmt: skip
        (
            good[0] + b"\n[1, 2]\n",
            prefix + "not a row of a sweep journal (a JSON object is expected)",
        ),
        (good[0] + b'\n{"variant": "1"}\n', prefix + "the row has no integer 'variant'"),
        (
            good[0] + b"\n" + json.dumps({**row, "variant": 9}).encode() + b"\n",
            prefix + "variant 9 is not one of the sweep's 0 to 2",
        ),  # fmt: skip
        (
            good[0] + b"\n" + json.dumps({**row, "extra": 1}).encode() + b"\n",
            prefix + "variant 1 has unknown column 'extra'",
        ),  # fmt: skip
        (
            good[0] + b"\n" + json.dumps({**row, "converged": "yes"}).encode() + b"\n",
            prefix + "variant 1: converged is 'yes', not a bool",
        ),  # fmt: skip
        (
            good[0] + b"\n" + json.dumps({**row, "iterations": 2**70}).encode() + b"\n",
            prefix + f"variant 1: iterations is {2**70}, not a int",
        ),  # fmt: skip
        (
            good[0] + b"\n" + json.dumps({**row, "gravity": 7.5}).encode() + b"\n",
            prefix + "variant 1 has gravity=7.5, the sweep's variant 1 has gravity=10.0",
        ),  # fmt: skip
    ]
    for text, message in cases:
        assert journal_error(finished, capsys, text) == message


def test_the_torn_last_line_of_an_interruption_is_dropped(finished, tmp_path):
    folder = tmp_path / "s"
    shutil.copytree(finished, folder)
    lines = (folder / "rows.jsonl").read_bytes().split(b"\n")
    (folder / "rows.jsonl").write_bytes(b"\n".join(lines[:2]) + b"\n" + lines[2][:20])
    plan = plan_sweep("chain-40", ["gravity=5,10,15"], fixed={"n": 4}, chain=2)
    assert sorted(read_journal(folder / "rows.jsonl", plan.spec(), plan.variants)) == [0, 1]
    assert main([*ARGS, "-o", str(folder), "--resume"]) == 0
    assert (folder / "rows.jsonl").read_bytes() != b""
    with pytest.raises(ModelError, match=r"line 1: not a row of a sweep journal"):
        (folder / "rows.jsonl").write_bytes(b"garbage\n")
        read_journal(folder / "rows.jsonl")
