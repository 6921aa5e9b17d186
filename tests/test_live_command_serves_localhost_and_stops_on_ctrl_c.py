"""``funicular live``: serves on 127.0.0.1, says where, stops cleanly on Ctrl-C or SIGTERM."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.request

import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from funicular.cli import main  # noqa: E402
from funicular.commands.live import exposure_warning  # noqa: E402


def _start(*args):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "funicular", "live", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _serve(args, pattern, check, stop_signal=signal.SIGINT):
    """Start ``funicular live ARGS``, wait for the line matching ``pattern``, run
    ``check(match)``, stop it with ``stop_signal``; returns (exit code, stdout, stderr)."""
    proc = _start(*args)
    try:
        found = None
        deadline = time.monotonic() + 60
        while found is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            found = re.search(pattern, line)
        assert found, "the command never printed its address"
        check(found)
        proc.send_signal(stop_signal)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_serves_the_page_on_localhost_and_stops_on_ctrl_c(stop_signal):
    def page_is_served(found):
        with urllib.request.urlopen(found.group(1), timeout=10) as response:
            assert response.status == 200 and b"<html" in response.read(2000).lower()

    code, out, err = _serve(
        ("chain-40", "--port", "0", "--no-browser"),
        r"funicular live: .* at (http://127\.0\.0\.1:\d+/)",
        page_is_served,
        stop_signal,
    )
    # Ctrl-C is how a user ends the viewer (exit 0); SIGTERM ends any command with 143
    assert code == (0 if stop_signal == signal.SIGINT else 143), err
    assert "funicular live: stopping" in out and "funicular live: stopped" in out
    assert "warning" not in err and "Traceback" not in err


def test_binding_beyond_loopback_is_warned_about():
    assert exposure_warning("127.0.0.1") is None and exposure_warning("::1") is None
    assert exposure_warning("localhost") is None
    assert "anyone who can reach this machine" in exposure_warning("0.0.0.0")
    assert "192.168.1.5" in exposure_warning("192.168.1.5")


def test_unknown_model_and_bad_port_are_input_errors(capsys):
    assert main(["live", "no-such-example", "--no-browser"]) == 2
    assert "neither a model file nor an example" in capsys.readouterr().err
    assert main(["live", "chain-40", "--port", "70000", "--no-browser"]) == 2
    assert "--port must be between 0 and 65535, got 70000" in capsys.readouterr().err
    assert main(["live", "chain-40", "--token", "", "--no-browser"]) == 2
    assert "--token: the token must not be empty" in capsys.readouterr().err
    assert main(["live", "chain-40", "--token", "a/b", "--no-browser"]) == 2
    assert "--token: the token may contain only letters" in capsys.readouterr().err


def test_beyond_loopback_the_printed_address_carries_a_random_token():
    """Listening on every interface, only a client given the printed address gets in."""
    import viser
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    def only_the_token_gets_in(found):
        port, token = found.group(1), found.group(2)
        assert len(token) >= 20
        origin, protocol = f"http://127.0.0.1:{port}", f"viser-v{viser.__version__}"

        def first_message(path):
            url = f"ws://127.0.0.1:{port}{path}"
            with connect(url, origin=origin, subprotocols=[protocol], max_size=None) as ws:
                try:
                    return ws.recv(timeout=10)
                except ConnectionClosed as exc:
                    return exc.rcvd.code

        assert first_message("/") == 1008
        assert isinstance(first_message(f"/?token={token}"), bytes)

    code, out, err = _serve(
        ("chain-40", "--host", "0.0.0.0", "--port", "0", "--no-browser"),
        r" at http://127\.0\.0\.1:(\d+)/\?websocket=ws://127\.0\.0\.1:\1/\?token=(\S+)",
        only_the_token_gets_in,
    )
    assert code == 0, err
    assert "warning: listening on 0.0.0.0" in err and "carries the token" in err
