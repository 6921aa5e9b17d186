"""Who may connect to the live viewer: its own page, holding the token when there is one.

A browser sends the ``Origin`` of the page that opens a websocket, and a page
cannot forge it. The viewer accepts a websocket only from its own page
(``http://127.0.0.1:PORT``, ``http://localhost:PORT``, ``http://[::1]:PORT`` or
the address it was started on), so that no other site open in the same
browser can read or edit the session. With a token (as Jupyter does), every
client must also present it as ``?token=...`` in the websocket address: the
address the viewer prints carries it; a client without an ``Origin`` (a
script, not a browser) is admitted by the token alone, and without a token it
is always refused.

Everything here is a pure function of the handshake's headers; the server
hook that applies it lives in :mod:`funicular.live.app`.

Examples
--------
>>> refusal("http://127.0.0.1:8080", "127.0.0.1:8080", "/", bound_host="127.0.0.1", port=8080)
>>> refusal("https://evil.example", "127.0.0.1:8080", "/", bound_host="127.0.0.1", port=8080)
"origin 'https://evil.example' is not this viewer's page"
>>> refusal("http://127.0.0.1:80", "", "/?token=k", bound_host="127.0.0.1", port=80, token="k")
"""

from __future__ import annotations

import hmac
import ipaddress
import string
from urllib.parse import parse_qs, urlsplit

from ..errors import ModelError

__all__ = [
    "TOKEN_CHARACTERS",
    "WILDCARD_HOSTS",
    "check_token",
    "is_loopback",
    "markdown_literal",
    "refusal",
]

WILDCARD_HOSTS = ("", "0.0.0.0", "::")


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback IP addresses (127.0.0.0/8, ::1).

    >>> is_loopback("localhost"), is_loopback("127.0.0.2"), is_loopback("10.0.0.1")
    (True, True, False)
    """
    host = host.strip("[]").lower()
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _ip_literal(host: str) -> bool:
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


def _host_of(header: str) -> str:
    """The host name of a ``Host`` header (``name:port`` or ``[v6]:port``), lower case."""
    try:
        return (urlsplit(f"//{header}").hostname or "").lower()
    except ValueError:
        return ""


def _origin_allowed(origin: str, request_host: str, bound_host: str, port: int) -> bool:
    try:
        parts = urlsplit(origin)
        origin_port = parts.port if parts.port is not None else 80
    except ValueError:
        return False
    hostname = (parts.hostname or "").lower()
    if parts.scheme != "http" or origin_port != port or not hostname:
        return False
    if parts.path or parts.query or parts.fragment or parts.username is not None:
        return False
    if is_loopback(hostname):
        return True
    bound = bound_host.strip("[]").lower()
    if bound not in WILDCARD_HOSTS:
        return hostname == bound
    # Listening on every interface: the page the browser shows is at whatever address it
    # used. Accept it when it is an IP literal (a name could be rebound to this machine by
    # another site) and it is the address the request came to.
    return _ip_literal(hostname) and hostname == _host_of(request_host)


def refusal(
    origin: str | None,
    request_host: str | None,
    path: str,
    *,
    bound_host: str,
    port: int,
    token: str | None = None,
) -> str | None:
    """Why a websocket handshake must be refused, or None to accept it.

    Parameters
    ----------
    origin : str or None
        The request's ``Origin`` header (None when absent).
    request_host : str or None
        The request's ``Host`` header.
    path : str
        The request target (``/?token=...`` carries a token).
    bound_host, port : str, int
        Where the viewer listens (the port actually bound).
    token : str, optional
        The secret given at start-up: every client must present it. Without
        one, a client with no ``Origin`` is always refused.

    Returns
    -------
    str or None
        A short reason (it goes into the close frame, so at most ~100 bytes of it
        are sent back) or None.
    """
    if origin is not None and not _origin_allowed(origin, request_host or "", bound_host, port):
        return f"origin {origin[:60]!r} is not this viewer's page"
    if token is None:
        if origin is None:
            return "a client without an Origin needs the viewer's token (start it with --token)"
        return None
    try:
        offered = parse_qs(urlsplit(path).query).get("token", [])
    except ValueError:
        offered = []
    if any(hmac.compare_digest(t.encode(), token.encode()) for t in offered):
        return None
    return "wrong or missing token"


TOKEN_CHARACTERS = frozenset(string.ascii_letters + string.digits + "-_.~")


def check_token(token: str | None) -> None:
    """ModelError unless ``token`` is None or 1-200 URL-safe characters (it goes into the URL).

    >>> check_token("a-b_c.d~e")
    >>> check_token("a b")
    Traceback (most recent call last):
    ...
    funicular.errors.ModelError: the token may contain only letters, digits and - _ . ~ (got 'a b')
    """
    if token is None:
        return
    if not token:
        raise ModelError("the token must not be empty")
    if len(token) > 200:
        raise ModelError(f"the token must be at most 200 characters, got {len(token)}")
    if not set(token) <= TOKEN_CHARACTERS:
        shown = token if len(token) <= 40 else token[:40] + "…"
        raise ModelError(f"the token may contain only letters, digits and - _ . ~ (got {shown!r})")


_MARKDOWN_PUNCTUATION = set("\\`*_{}[]()#+-!|~")


def markdown_literal(text: str) -> str:
    """``text`` as literal markdown: no markup, no HTML, one line.

    viser renders GUI markdown with raw HTML enabled, so a model's name or
    units (data from a file) must never reach it unescaped: a ``<script>`` in a
    shared model file would run in the viewer's page, with the page's right to
    drive the session.

    >>> markdown_literal("<img src=x onerror=alert(1)> **bold**")
    '&lt;img src=x onerror=alert\\\\(1\\\\)&gt; \\\\*\\\\*bold\\\\*\\\\*'
    """
    out = "".join(f"\\{c}" if c in _MARKDOWN_PUNCTUATION else c for c in str(text))
    out = out.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return " ".join(out.splitlines())
