"""Model strings as data in every file format: one escape per context.

A model's name, its units and its group names come from a file and may hold
anything (quotes, newlines, control characters). Every writer passes them
through one of these functions, so that no string can end a comment, a
record, a string literal or a spreadsheet cell early:

- :func:`one_line`: comment lines and single-line records (OBJ, DXF, CSV
  headers, which start with a column name, so no cell reads as a formula):
  control characters and line or paragraph separators become spaces, so the
  text stays on its line.
- :func:`python_text`: the body of a Python string literal (the OpenSees
  script's docstring): one line, with backslashes and quotes escaped, so the
  literal reads back as the text and never ends early.
- :func:`token`: an OBJ ``key=value`` item: percent-escapes what would split
  or end it (:func:`untoken` reads it back).
"""

from __future__ import annotations

import unicodedata
from urllib.parse import quote, unquote

__all__ = ["one_line", "python_text", "terminal_text", "token", "untoken"]

# control characters and the separators that str.splitlines (and editors) break lines at
_BREAKING = frozenset(("Cc", "Cf", "Cs", "Zl", "Zp"))


def one_line(text: str, limit: int | None = None) -> str:
    """``text`` on one line: control, format and separator characters become spaces.

    ``limit`` clips the result to that many UTF-8 bytes (DXF strings hold 255).

    >>> one_line('a\\nb\\r\\x00c\\u2028d')
    'a b  c d'
    """
    out = "".join(" " if unicodedata.category(c) in _BREAKING else c for c in str(text))
    if limit is not None:
        raw = out.encode("utf-8")[:limit]
        out = raw.decode("utf-8", errors="ignore")
    return out


# what a terminal may act on: C0 controls but tab, newline and carriage return (progress
# lines rewrite themselves with it), DEL, C1 controls, and format characters (bidi
# overrides reorder what the reader sees)
_TERMINAL_KEEP = frozenset("\t\n\r")


def terminal_text(text: str) -> str:
    r"""``text`` safe to print to a terminal: controls it could act on written as escapes.

    >>> terminal_text("kN\x1b[2J\u202e\n")
    'kN\\x1b[2J\\u202e\n'
    """
    text = str(text)
    if text.isprintable():  # no control, format or separator character (space aside)
        return text
    out = []
    for c in text:
        if c in _TERMINAL_KEEP or c.isprintable() or unicodedata.category(c) == "Zs":
            out.append(c)
        else:
            code = ord(c)
            if code < 0x100:
                out.append(f"\\x{code:02x}")
            elif code < 0x10000:
                out.append(f"\\u{code:04x}")
            else:
                out.append(f"\\U{code:08x}")
    return "".join(out)


def python_text(text: str) -> str:
    r"""``text`` as the body of a Python string literal (any quotes), on one line.

    >>> print(python_text('say "hi" \\ now'))
    say \"hi\" \\ now
    """
    return one_line(text).replace("\\", "\\\\").replace('"', '\\"').replace("'", "\\'")


def token(text: str) -> str:
    """``text`` as one whitespace-free token: ``%``, ``=``, ``#``, spaces and controls escaped.

    >>> token("kN m=1%")
    'kN%20m%3D1%25'
    """
    return quote(str(text), safe="/!$&'()*+,;:@[]{}|^~`<>?\"-._")


def untoken(text: str) -> str:
    """The text :func:`token` escaped (other text reads back as it is)."""
    return unquote(text)
