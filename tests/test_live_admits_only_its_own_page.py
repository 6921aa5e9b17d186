"""Only the viewer's own page (or a program with its token) may open the websocket.

A page on another site, open in the same browser, must not read the model or
press a button: its websocket is closed (1008, policy violation) before a
single message goes out. The viewer's page, at 127.0.0.1 or localhost, gets
the scene; a client without an ``Origin`` needs the start-up token. Strings
from a model file reach the page only as literal text (viser renders GUI
markdown with raw HTML).
"""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

viser = pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from websockets.exceptions import ConnectionClosed  # noqa: E402 - after the importorskip
from websockets.sync.client import connect  # noqa: E402

from funicular.examples import chain  # noqa: E402
from funicular.io.model_file import model_document  # noqa: E402
from funicular.live.access import markdown_literal, refusal  # noqa: E402
from funicular.live.app import LiveApp  # noqa: E402
from live_page import app_fixture, connected  # noqa: E402
from live_page import wait as _wait  # noqa: E402

PROTOCOL = f"viser-v{viser.__version__}"

app = app_fixture(lambda: chain(6), scope="module", token="s3cret-token")


def _session(port, *, origin=None, path="/", max_messages=1, timeout=5.0):
    """(messages received, close code or None) of one websocket client."""
    received = []
    with connect(
        f"ws://127.0.0.1:{port}{path}",
        subprotocols=[PROTOCOL],
        origin=origin,
        max_size=None,
        open_timeout=timeout,
    ) as ws:
        try:
            while len(received) < max_messages:
                received.append(ws.recv(timeout=timeout))
        except ConnectionClosed as exc:
            return received, exc.rcvd.code if exc.rcvd is not None else None
        except TimeoutError:
            pass
    return received, None


@pytest.mark.parametrize(
    "origin",
    [
        "https://evil.example",
        "http://evil.example:{port}",
        "http://127.0.0.1:1",  # the right host on another port: another local site
        "null",  # a sandboxed frame or a file:// page
        "http://127.0.0.1.evil.example:{port}",
    ],
)
def test_a_foreign_page_is_refused_before_any_message(app, origin):
    origin = origin.format(port=app.port)
    before = len(app.refused)
    received, code = _session(app.port, origin=origin)
    assert received == [] and code == 1008
    assert app.refused[before:] == [f"origin {origin!r} is not this viewer's page"]


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost"])
def test_the_viewers_own_page_gets_the_scene_with_the_token(app, host):
    origin = f"http://{host}:{app.port}"
    received, code = _session(app.port, origin=origin, path="/?token=s3cret-token")
    assert code is None and len(received) == 1 and len(received[0]) > 100
    assert _session(app.port, origin=origin) == ([], 1008)  # the page without the token
    assert app.refused[-1] == "wrong or missing token"


def test_without_a_token_the_viewers_own_page_is_admitted_by_its_origin():
    with LiveApp(chain(3), port=0, start=False) as live:
        received, code = _session(live.port, origin=f"http://127.0.0.1:{live.port}")
        assert code is None and len(received) == 1 and live.refused == []
        assert live.url == f"http://127.0.0.1:{live.port}/"


def test_the_printed_address_carries_the_token(app):
    assert app.url == (
        f"http://127.0.0.1:{app.port}/?websocket=ws://127.0.0.1:{app.port}/?token=s3cret-token"
    )


@pytest.mark.parametrize(
    "token, message",
    [
        ("", "the token must not be empty"),
        ("a b", "the token may contain only letters, digits and - _ . ~ (got 'a b')"),
        ("x&y=1", "the token may contain only letters, digits and - _ . ~ (got 'x&y=1')"),
        ("k" * 201, "the token must be at most 200 characters, got 201"),
    ],
)
def test_a_token_that_cannot_travel_in_the_address_is_refused(token, message):
    from funicular.errors import ModelError

    with pytest.raises(ModelError, match=re.escape(message)):
        LiveApp(chain(3), port=0, start=False, token=token)


def test_a_client_without_origin_needs_the_token(app):
    assert _session(app.port) == ([], 1008)
    assert app.refused[-1] == "wrong or missing token"
    assert _session(app.port, path="/?token=wrong") == ([], 1008)
    received, code = _session(app.port, path="/?token=s3cret-token")
    assert code is None and len(received) == 1 and len(received[0]) > 100


def test_without_a_token_a_client_without_origin_is_always_refused():
    with LiveApp(chain(3), port=0, start=False) as live:
        assert _session(live.port, path="/?token=") == ([], 1008)
        assert live.refused == [
            "a client without an Origin needs the viewer's token (start it with --token)"
        ]


def _open_example_messages(app, name):
    """The bytes a tab sends to announce itself and set its Open dropdown to ``name``."""
    import msgspec.msgpack
    from viser._messages import GuiUpdateMessage, ViewerCameraMessage

    camera = ViewerCameraMessage(
        (1.0, 0.0, 0.0, 0.0), (5.0, -5.0, 3.0), 1.0, 0.01, 100.0, 480, 640, (0, 0, 0), (0, 0, 1)
    )
    choose = GuiUpdateMessage(app.panels.model.model_dd._impl.uuid, {"value": name})
    return [msgspec.msgpack.encode(m.as_serializable_dict()) for m in (camera, choose)]


def _send(port, messages, origin):
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[PROTOCOL], origin=origin) as ws:
        try:
            for data in messages:
                ws.send(data)
            while True:
                ws.recv(timeout=1.0)
        except (ConnectionClosed, TimeoutError):
            pass


def test_a_foreign_page_cannot_open_another_model_but_the_own_page_can():
    with LiveApp(chain(6), port=0, start=False) as live:
        before = model_document(live.session.model)
        data = _open_example_messages(live, "chain-40")
        _send(live.port, data, origin="https://evil.example")  # returns once it is closed
        assert live.refused == ["origin 'https://evil.example' is not this viewer's page"]
        assert _wait(lambda: connected(live) == 0)  # viser's handler ended, nothing read
        live.session.flush()
        assert model_document(live.session.model) == before
        _send(live.port, data, origin=f"http://127.0.0.1:{live.port}")  # the same, admitted
        assert _wait(lambda: live.session.model.n_particles == 42)


_BOUND = st.sampled_from(["127.0.0.1", "0.0.0.0", "localhost", "192.168.1.5", "::"])
_NAMES = st.sampled_from(
    ["127.0.0.1", "localhost", "[::1]", "192.168.1.5", "10.0.0.7", "evil.example", "127.0.0.1.x.io"]
)
_ORIGINS = st.one_of(
    st.text(max_size=40),
    st.builds(
        "{}://{}{}{}".format,
        st.sampled_from(["http", "https", "ws", "file", "HTTP"]),
        _NAMES,
        st.one_of(st.just(""), st.integers(0, 70000).map(":{}".format)),
        st.sampled_from(["", "/", "/x", "?a=1", "#f"]),
    ),
)


@given(origin=_ORIGINS, bound=_BOUND, port=st.sampled_from([80, 8080, 8081]), host=_NAMES)
def test_an_admitted_origin_is_plain_http_at_the_viewers_host_and_port(origin, bound, port, host):
    """Whatever the Origin header says, an admitted one is http://HOST:PORT and nothing more."""
    from urllib.parse import urlsplit

    request_host = f"{host}:{port}"
    if refusal(origin, request_host, "/", bound_host=bound, port=port) is not None:
        return
    parts = urlsplit(origin)
    assert parts.scheme == "http" and (parts.port or 80) == port
    assert not parts.path and not parts.query and not parts.fragment
    name = parts.hostname
    assert (
        name in ("127.0.0.1", "localhost", "::1")
        or name == bound
        or (bound in ("0.0.0.0", "::") and f"{name}:{port}" == request_host.strip("[]"))
    )


@pytest.mark.parametrize(
    "bound, origin, request_host, admitted",
    [
        ("0.0.0.0", "http://192.168.1.5:8080", "192.168.1.5:8080", True),
        ("0.0.0.0", "http://192.168.1.5:8080", "192.168.1.6:8080", False),
        ("0.0.0.0", "http://rebound.example:8080", "rebound.example:8080", False),
        ("192.168.1.5", "http://192.168.1.5:8080", "192.168.1.5:8080", True),
        ("192.168.1.5", "http://10.0.0.1:8080", "10.0.0.1:8080", False),
        ("127.0.0.1", "http://[::1]:8080", "[::1]:8080", True),
        ("127.0.0.1", "https://127.0.0.1:8080", "127.0.0.1:8080", False),
    ],
)
def test_listening_beyond_loopback_admits_the_address_the_page_was_opened_at(
    bound, origin, request_host, admitted
):
    got = refusal(origin, request_host, "/", bound_host=bound, port=8080)
    assert (got is None) == admitted, got


def test_strings_from_a_model_file_reach_the_page_as_text(tmp_path):
    model = chain(4)
    model = model.replace(units={**model.units, "force": "<img src=x onerror=alert(1)>"})
    with LiveApp(model, port=0, start=False) as live:
        live.panels.status.update(force=True)
        assert "<img" not in live.panels.status.status_md.content
        assert "&lt;img src=x onerror=alert\\(1\\)&gt;" in live.panels.status.status_md.content
        from viser import UploadedFile

        live.files.open_upload(UploadedFile("<script>alert(1)</script>.json", b"{not json"))
        assert "<script>" not in live.message_md.content
        assert "<script>" in live.messages[-1]  # the log keeps the name as it was


@given(st.text(max_size=60))
def test_markdown_literal_leaves_no_tag_and_no_markup(text):
    out = markdown_literal(text)
    assert "<" not in out and ">" not in out and "\n" not in out
    for c in "*_`[]":
        assert c not in out.replace(f"\\{c}", "")


def _masked_frame(payload: bytes) -> bytes:
    """One binary websocket frame as a client sends it (masked)."""
    import os
    import struct

    mask = os.urandom(4)
    n = len(payload)
    if n < 126:
        head = bytes([0x82, 0x80 | n])
    elif n < 65536:
        head = bytes([0x82, 0x80 | 126]) + struct.pack("!H", n)
    else:
        head = bytes([0x82, 0x80 | 127]) + struct.pack("!Q", n)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def test_frames_sent_with_the_handshake_by_a_refused_client_are_never_read(app):
    """A client may send its frames in the same packet as its upgrade request: refused,
    none of them may reach viser (no client registered, no widget changed)."""
    import base64
    import os
    import socket

    request = (
        f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{app.port}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}"
        f"\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {PROTOCOL}\r\n"
        f"Origin: http://127.0.0.1:{app.port}\r\n\r\n"  # the right page, but no token
    ).encode()
    frames = b"".join(_masked_frame(m) for m in _open_example_messages(app, "chain-40"))
    before = len(app.refused)
    with socket.create_connection(("127.0.0.1", app.port), timeout=5) as raw:
        raw.sendall(request + frames)
        assert _wait(lambda: len(app.refused) > before)
    # the socket is gone: viser's handler would read what is queued, then end
    assert _wait(lambda: connected(app) == 0)
    assert app.panels.model.model_dd.value == "(current)" and not app.server.get_clients()
    assert app.refused[-1] == "wrong or missing token"
    app.session.flush()
    assert app.session.model.n_particles == 7
