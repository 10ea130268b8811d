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
from dataclasses import dataclass
from pathlib import Path
from types import FrameType

import pytest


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


@dataclass(frozen=True)
class Result:
    """A command's exit status and output."""

    status: int
    stdout: str
    stderr: str


def call(capsys: pytest.CaptureFixture[str], *args: str | Path, seconds: float = 30) -> Result:
    """``rsolc ARGS`` in this process (fast; the fuzz suites' bulk): its exit
    status and output, within ``seconds``."""
    from rsolc_cli import main as cli_main

    capsys.readouterr()
    status = 0
    with deadline(seconds):
        try:
            cli_main.main([str(a) for a in args])
        except SystemExit as exc:
            status = exc.code if isinstance(exc.code, int) else 1
    out = capsys.readouterr()
    return Result(status, out.out, out.err)


def one_line(res: Result, *fragments: str | Path, status: int = 2) -> str:
    """The one error line, checked: the exit status, no traceback, one line
    (``rsolc: error: ...`` for a user error), each fragment in it."""
    assert res.status == status, res
    assert "Traceback" not in res.stderr, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    if status == 2:
        assert lines[0].startswith("rsolc: error: "), lines[0]
    for fragment in map(str, fragments):
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


#: A valid Beard–Maxwell material (the fuzz suites' material JSON and table rows).
MATERIAL = {
    "n": 3.75,
    "k": 4.47,
    "sigma": 0.15,
    "psi": 0.13,
    "omega": 0.04,
    "B": 0.01,
    "rho_d": 0.004,
    "rho_v": 0.003,
}
