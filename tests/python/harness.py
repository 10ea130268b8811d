"""What the test files share: ``run`` (the CLI as a subprocess) and a deadline for
calls that might hang."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from types import FrameType


class Deadline(BaseException):
    """Raised by the alarm: not an Exception, so neither a reader nor the CLI's
    funnel can swallow it."""


@contextlib.contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Fail a call that runs longer than ``seconds`` (a hang is a failure too)."""

    def _alarm(signum: int, frame: FrameType | None) -> None:
        raise Deadline(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def run(
    *args: str | Path,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout: float | None = None,
) -> subprocess.CompletedProcess[str]:
    """``rsolc ARGS`` as the user runs it: a subprocess of this Python, output
    captured as text, never raising on its exit status (``env`` adds to the
    environment)."""
    return subprocess.run(
        [sys.executable, "-m", "rsolc_cli.main", *map(str, args)],
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
        timeout=timeout,
        env=None if env is None else {**os.environ, **env},
    )
