"""``funicular live``: serves on 127.0.0.1, says where, stops cleanly on Ctrl-C or SIGTERM.

Stopping is bounded: the process is gone within ``STOP_SECONDS`` of the signal, with
two CPU-bound processes beside it, and even when the viewer itself never stops. A host
it cannot listen on is an input error at once. Every wait here waits for a state (a
line printed, the process gone); the timeouts only bound a test that fails.
"""

from __future__ import annotations

import errno
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import urllib.request

import pytest

pytest.importorskip("viser", reason="the live viewer needs the 'live' extra (viser)")

from funicular.cli import main  # noqa: E402
from funicular.commands.live import STOP_SECONDS, exposure_warning  # noqa: E402
from live_page import window_payload  # noqa: E402

#: What a loaded machine may add to the bound: the interpreter's start-up is not part of
#: the contract, and a process starved of the CPU reaches its own deadline late.
MARGIN = 25.0
START_TIMEOUT = 120.0
ADDRESS = r"funicular live: .* at (http://127\.0\.0\.1:\d+/)"

#: Run in place of ``python -m funicular``: a viewer whose stop never returns.
NEVER_STOPS = (
    "import sys, threading\n"
    "from funicular.live.app import LiveApp\n"
    "LiveApp.stop = lambda self: threading.Event().wait()\n"
    "from funicular.cli import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


class Command:
    """``funicular live ARGS`` in a subprocess, its output read line by line in threads."""

    def __init__(self, *args: str, program: str | None = None) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        start = ["-c", program] if program else ["-m", "funicular"]
        self.proc = subprocess.Popen(
            [sys.executable, *start, "live", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.out: list[str] = []
        self.err: list[str] = []
        self._readers = [
            threading.Thread(target=self._read, args=(self.proc.stdout, self.out, True)),
            threading.Thread(target=self._read, args=(self.proc.stderr, self.err, False)),
        ]
        for reader in self._readers:
            reader.start()

    def _read(self, stream, into: list[str], announce: bool) -> None:
        for line in stream:
            into.append(line)
            if announce:
                self.lines.put(line)
        if announce:
            self.lines.put(None)

    def wait_for(self, pattern: str) -> re.Match:
        """The first stdout line matching ``pattern`` (fails if the output ends first)."""
        while True:
            try:
                line = self.lines.get(timeout=START_TIMEOUT)
            except queue.Empty:
                pytest.fail(f"no line matching {pattern!r} within {START_TIMEOUT:g} s")
            if line is None:
                pytest.fail(f"the command ended without a line matching {pattern!r}: {self}")
            found = re.search(pattern, line)
            if found:
                return found

    def stopped_within(self, seconds: float) -> int:
        """The exit code, once the process ended (fails if it runs ``seconds`` more)."""
        try:
            code = self.proc.wait(timeout=seconds)
        except subprocess.TimeoutExpired:
            pytest.fail(f"still running {seconds:g} s after the signal: {self}")
        for reader in self._readers:
            reader.join(timeout=60)
        return code

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=60)

    def __str__(self) -> str:
        return f"stdout {''.join(self.out)!r}, stderr {''.join(self.err)!r}"


@pytest.fixture
def busy_cores():
    """Two CPU-bound processes beside the test (a loaded machine), killed after it."""
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield burners
    for burner in burners:
        burner.kill()
        burner.wait(timeout=60)


def _serve(args, pattern, check, stop_signal=signal.SIGINT, program=None):
    """Start ``funicular live ARGS``, wait for the line matching ``pattern``, run
    ``check(match)``, stop it with ``stop_signal``; (exit code, stdout, stderr) once it
    ended, which must be within ``STOP_SECONDS`` (and the margin)."""
    command = Command(*args, program=program)
    try:
        check(command.wait_for(pattern))
        command.proc.send_signal(stop_signal)
        code = command.stopped_within(STOP_SECONDS + MARGIN)
    finally:
        command.close()
    return code, "".join(command.out), "".join(command.err)


def _page_is_served(found):
    with urllib.request.urlopen(found.group(1), timeout=60) as response:
        assert response.status == 200 and b"<html" in response.read(2000).lower()


EXIT = {signal.SIGINT: 0, signal.SIGTERM: 143}
SIGNALS = pytest.mark.parametrize(
    "stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"]
)


@SIGNALS
def test_serves_the_page_on_localhost_and_stops_on_ctrl_c(stop_signal):
    code, out, err = _serve(
        ("chain-40", "--port", "0", "--no-browser"), ADDRESS, _page_is_served, stop_signal
    )
    # Ctrl-C is how a user ends the viewer (exit 0); SIGTERM ends any command with 143
    assert code == EXIT[stop_signal], err
    stopping = "funicular live: stopping\n(viser) Server stopped\nfunicular live: stopped\n"
    assert out.endswith(stopping)
    assert err == ("funicular: terminated\n" if stop_signal == signal.SIGTERM else "")


@SIGNALS
def test_it_stops_within_its_bound_beside_two_cpu_bound_processes(busy_cores, stop_signal):
    code, out, err = _serve(
        ("grid-25", "--port", "0", "--no-browser"), ADDRESS, _page_is_served, stop_signal
    )
    assert all(burner.poll() is None for burner in busy_cores)  # the load lasted
    assert code == EXIT[stop_signal], err
    assert "funicular live: stopped" in out and "Traceback" not in err


@SIGNALS
def test_a_viewer_that_never_stops_is_cut_short_at_the_deadline(stop_signal):
    code, out, err = _serve(
        ("chain-40", "--port", "0", "--no-browser"),
        ADDRESS,
        lambda found: None,
        stop_signal,
        program=NEVER_STOPS,
    )
    assert code == EXIT[stop_signal], err
    assert out.endswith("funicular live: stopping\n")  # never "stopped": cut short
    assert err == f"funicular live: warning: still stopping after {STOP_SECONDS:g} s; exiting now\n"


def _resolver_says(host: str) -> str:
    """What the resolver says about ``host`` (the oracle for a name that does not resolve)."""
    with pytest.raises(socket.gaierror) as failed:
        socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    return failed.value.strerror


@pytest.mark.parametrize("host", ["10.255.255.1", "999.1.1.1", "nosuch.invalid"])
def test_a_host_it_cannot_listen_on_is_an_input_error_at_once(host):
    if host == "10.255.255.1":
        reason = os.strerror(errno.EADDRNOTAVAIL)  # not an address of this machine
    else:
        reason = _resolver_says(host)
    done = subprocess.run(
        [sys.executable, "-m", "funicular", "live", "chain-40", "--host", host, "--port", "0"],
        capture_output=True,
        text=True,
        timeout=START_TIMEOUT,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr == f"funicular: error: cannot listen on {host}:0: {reason}\n"
    assert done.stdout == ""  # no server started, so none "stopped"


def test_a_server_thread_that_binds_nothing_is_an_error_not_a_hang(monkeypatch):
    """viser's thread tries its ports, fails and ends: the viewer sees it and says so."""
    from funicular.errors import ModelError
    from funicular.examples import chain
    from funicular.live import app as live_app

    monkeypatch.setattr(live_app, "check_listen", lambda host, port: None)  # let viser try
    message = "cannot listen on 10.255.255.1:0: the server's thread ended without binding a port"
    with pytest.raises(ModelError, match=f"^{re.escape(message)}$"):
        live_app.LiveApp(chain(3), host="10.255.255.1", port=0, start=False)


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
        assert re.fullmatch(r"[A-Za-z0-9_-]{24}", token)  # 18 random bytes, URL-safe
        origin, protocol = f"http://127.0.0.1:{port}", f"viser-v{viser.__version__}"

        def first_message(path):
            url = f"ws://127.0.0.1:{port}{path}"
            with connect(url, origin=origin, subprotocols=[protocol], max_size=None) as ws:
                try:
                    return ws.recv(timeout=60)
                except ConnectionClosed as exc:
                    return exc.rcvd.code

        assert first_message("/") == 1008
        assert b"/funicular/" in window_payload(first_message(f"/?token={token}"))  # the scene

    code, out, err = _serve(
        ("chain-40", "--host", "0.0.0.0", "--port", "0", "--no-browser"),
        r" at http://127\.0\.0\.1:(\d+)/\?websocket=ws://127\.0\.0\.1:\1/\?token=(\S+)",
        only_the_token_gets_in,
    )
    assert code == 0, err
    assert "warning: listening on 0.0.0.0" in err and "carries the token" in err
