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


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_serves_the_page_on_localhost_and_stops_on_ctrl_c(stop_signal):
    proc = _start("chain-40", "--port", "0", "--no-browser")
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            m = re.search(r"funicular live: .* at (http://127\.0\.0\.1:\d+/)", line)
            url = m.group(1) if m else None
        assert url, "the command never printed its address"
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200 and b"<html" in response.read(2000).lower()
        proc.send_signal(stop_signal)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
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
    assert "--token must not be empty" in capsys.readouterr().err
