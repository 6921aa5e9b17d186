"""Suite-wide settings.

``FUNICULAR_NO_SKIPS=1`` (set by ``scripts/test.sh``, the README's test command, which
installs every optional part) turns any skipped test into a failed run: a test skipped
because an extra or a browser is missing proves nothing, so CI must not pass on it.
"""

import os

import pytest


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    if not os.environ.get("FUNICULAR_NO_SKIPS"):
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    skipped = reporter.stats.get("skipped", []) if reporter is not None else []
    if skipped and session.exitstatus == 0:
        reasons = sorted({str(r.longrepr[-1]) if isinstance(r.longrepr, tuple) else str(r.longrepr)
                          for r in skipped})  # fmt: skip
        print(
            f"\n{len(skipped)} test(s) skipped with FUNICULAR_NO_SKIPS set: " + "; ".join(reasons)
        )
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
