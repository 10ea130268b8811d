"""What the test files share: ``run`` (the CLI as a subprocess) and a deadline for
calls that might hang."""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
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


def limit_memory(limit_bytes: int) -> Callable[[], None]:
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    return limit


def child_env(extra: dict[str, str] | None) -> dict[str, str]:
    """This environment (plus ``extra``) with PYTHONPATH made absolute: a child
    that runs in another folder still finds the tree under test."""
    env = {**os.environ, **(extra or {})}
    if env.get("PYTHONPATH"):
        parts = env["PYTHONPATH"].split(os.pathsep)
        env["PYTHONPATH"] = os.pathsep.join(str(Path(p).resolve()) for p in parts if p)
    return env


def command(*args: str | Path) -> list[str]:
    """The argv of ``rsolc ARGS`` run by this Python (for a Popen of one's own)."""
    return [sys.executable, "-m", "rsolc_cli.main", *map(str, args)]


def run(
    *args: str | Path,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout: float | None = None,
    memory_bytes: int | None = None,
) -> subprocess.CompletedProcess[str]:
    """``rsolc ARGS`` as the user runs it: a subprocess of this Python, output
    captured as text, never raising on its exit status (``env`` adds to the
    environment; ``memory_bytes`` caps the child's address space)."""
    return subprocess.run(
        command(*args),
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
        timeout=timeout,
        env=child_env(env),
        preexec_fn=None if memory_bytes is None else limit_memory(memory_bytes),
    )
