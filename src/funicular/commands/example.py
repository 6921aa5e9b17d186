"""``funicular example NAME [--param value ...] -o MODEL.json``: write an example's model file.

Parameters are read from the builder's signature: ``--rest-length 0.3`` (or
``--rest_length``), with the value converted to the parameter's type
(numbers, ``true`` / ``false``, a choice, or JSON for lists such as
``--supports "[[0, 0], [4, 7]]"``). ``funicular example NAME --help`` lists
them with their defaults. Counts that size a model are bounded (see
:data:`funicular.examples.MAX_PARTICLES`).
"""

from __future__ import annotations

import argparse
import json
import math
import types
import typing
from collections.abc import Sequence
from typing import Any

from ..errors import ModelError
from ..examples import EXAMPLES, build, parameters
from ..io.model_file import model_document, write_model
from ..io.outputs import Outputs
from ._common import add_overwrite_option, output_file

NAME = "example"
HELP = "write the model file of a built-in example (with any builder parameter changed)"
ORDER = 21

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", help="example name (see `funicular examples`)")
    p.add_argument(
        "params",
        nargs=argparse.REMAINDER,
        metavar="--param value",
        help="builder parameters, e.g. --n 31 --stiffness 1e5; and -o MODEL.json",
    )
    p.add_argument(
        "-o",
        "--output",
        type=output_file(".json"),
        help="model file to write (JSON); default: print it",
    )
    add_overwrite_option(p)


class _Expected(Exception):
    """A value did not convert: what was expected, in words."""


def _to_bool(text: str) -> bool:
    if text.lower() in _TRUE:
        return True
    if text.lower() in _FALSE:
        return False
    raise _Expected("true or false")


def _to_int(text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise _Expected("an integer") from None
    if not value.is_integer():
        raise _Expected("an integer")
    return int(value)


def _to_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _Expected("a number") from None
    if not math.isfinite(value):
        raise _Expected("a finite number")
    return value


def _to_json(text: str, origin: Any, default: Any) -> Any:
    """Sequences and anything else: JSON (lists of numbers, lists of pairs)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        example = json.dumps(default) if isinstance(default, (list, tuple)) else "[1, 2]"
        raise _Expected(f"a JSON list such as {example}") from None
    if origin is not None and issubclass(origin, Sequence) and not isinstance(value, list):
        raise _Expected("a JSON list")
    return value


_SCALARS = {bool: _to_bool, int: _to_int, float: _to_float, str: str}


def _convert(text: str, kind: Any, default: Any) -> Any:
    origin = typing.get_origin(kind)
    if origin is typing.Literal:
        choices = typing.get_args(kind)
        if text not in choices:
            raise _Expected("one of " + ", ".join(repr(c) for c in choices))
        return text
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(kind) if a is not type(None)]
        if text.lower() in ("none", "null") and len(options) < len(typing.get_args(kind)):
            return None
        kind = options[0] if len(options) == 1 else Any
        origin = typing.get_origin(kind)
    if kind in _SCALARS:
        return _SCALARS[kind](text)
    return _to_json(text, origin, default)


def convert(name: str, param: str, text: str, kind: Any, default: Any) -> Any:
    """Turn the command-line ``text`` into a value of the builder parameter's type."""
    try:
        return _convert(text, kind, default)
    except _Expected as exc:
        raise ModelError(f"example {name!r}: --{param} expects {exc}, got {text!r}") from None


def parse_params(name: str, tokens: Sequence[str]) -> dict[str, Any]:
    """``--name value`` pairs of example ``name``'s builder parameters, converted."""
    known = parameters(name)
    out: dict[str, Any] = {}
    i = 0
    tokens = list(tokens)
    while i < len(tokens):
        token = tokens[i]
        if not token.startswith("--") or len(token) <= 2:
            raise ModelError(
                f"example {name!r}: expected --parameter value, got {token!r}; "
                "parameters: " + ", ".join("--" + p.replace("_", "-") for p in known)
            )
        key, _, inline = token[2:].partition("=")
        param = key.replace("-", "_")
        if param not in known:
            raise ModelError(
                f"example {name!r} has no parameter --{key}; its parameters are: "
                + ", ".join("--" + p.replace("_", "-") for p in known)
            )
        if inline:
            text = inline
            i += 1
        else:
            if i + 1 >= len(tokens):
                raise ModelError(f"example {name!r}: --{key} needs a value")
            text = tokens[i + 1]
            i += 2
        default, kind = known[param]
        out[param] = convert(name, key, text, kind, default)
    return out


def split_output(tokens: Sequence[str], options: Sequence[str]) -> tuple[dict[str, str], list]:
    """Take the command's own options (``-o X``, ``--output=X``) out of the parameter tokens."""
    found: dict[str, str] = {}
    rest: list[str] = []
    tokens = list(tokens)
    i = 0
    while i < len(tokens):
        key, has_inline, inline = tokens[i].partition("=")
        if key in options and has_inline:
            found[key] = inline
            i += 1
        elif tokens[i] in options:
            if i + 1 >= len(tokens):
                raise ModelError(f"{tokens[i]} needs a value")
            found[tokens[i]] = tokens[i + 1]
            i += 2
        else:
            rest.append(tokens[i])
            i += 1
    return found, rest


def wants_help(tokens: Sequence[str]) -> bool:
    """Whether ``-h`` / ``--help`` is among the tokens after an example's name."""
    return any(token in ("-h", "--help") for token in tokens)


def example_help(name: str) -> str:
    """The example's description and its parameters with their defaults, for ``--help``."""
    known = parameters(name)
    width = max((len(p) for p in known), default=0) + 2
    lines = [f"{name}: {EXAMPLES[name][1]}", "parameters (default):"]
    for param, (default, _) in known.items():
        flag = "--" + param.replace("_", "-")
        lines.append(f"  {flag:<{width + 2}} {default!r}")
    return "\n".join(lines)


def known_example(name: str) -> str:
    """``name`` when it is a built-in example, else an error listing them."""
    if name not in EXAMPLES:
        known = ", ".join(EXAMPLES)
        raise ModelError(f"unknown example {name!r}; the examples are: {known}")
    return name


def run(args: argparse.Namespace) -> int:
    name = known_example(args.name)
    found, tokens = split_output(args.params, ("-o", "--output"))
    if wants_help(tokens):
        print(example_help(name))
        return 0
    overwrite = args.overwrite or "--overwrite" in tokens
    tokens = [token for token in tokens if token != "--overwrite"]
    output = found.get("-o", found.get("--output", args.output))
    outputs = Outputs(overwrite=overwrite)
    target = outputs.file(output, "-o", suffixes=(".json",), kind="model")
    model = build(name, **parse_params(name, tokens))
    if target is None:
        print(json.dumps(model_document(model), indent=1, allow_nan=False))
        return 0
    with outputs.writing() as staged:
        write_model(staged(target), model)
    print(
        f"wrote {target}: {model.n_particles} particles, {model.n_springs} springs, "
        f"{int(model.fixed.all(axis=1).sum())} supports"
    )
    return 0
