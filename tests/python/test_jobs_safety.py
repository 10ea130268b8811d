"""`rsolc simulate` under concurrency and signals (issue 15): one writer per output,
workers that die with their parent, a prompt Ctrl-C.

Every run names the session's --cache-dir and a short --start/--end span (as
test_cli_simulate.py does), so nothing touches ~/.cache.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from rsolc.dataset.draws import SimulationConfig
from rsolc.dataset.jobs import JobInputs, prepare_job, simulate_dataset
from rsolc.dataset.parts import output_lock
from rsolc.dataset.store import read_dataset
from rsolc.errors import InputError

# 16 shards of 250 curves (the command's shard size) at 1 Hz: a few seconds per shard.
BIG = ["-q", "-n", "4000", "--rate", "1", "--seed", "5", "--workers", "2"]
LOCKED = re.compile(r"^rsolc: error: .*: another rsolc run is writing this output")


@pytest.fixture(scope="module")
def job(span: list[str]) -> JobInputs:
    return prepare_job(cache_dir=span[1], start=span[3], end=span[5])


class Run:
    """``rsolc simulate ARGS`` in a subprocess; its stderr goes to a file (a pipe would
    be held open by any worker that outlives it)."""

    def __init__(self, log: Path, *args: str) -> None:
        # A child started from a non-interactive shell may inherit SIGINT ignored;
        # restore Python's handler so that SIGINT is the user's Ctrl-C.
        code = (
            "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
            "from rsolc_cli.main import main; main()"
        )
        self.log = log
        with log.open("w") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", code, "simulate", *args],
                stdout=subprocess.DEVNULL,
                stderr=err,
                text=True,
            )

    def wait(self, timeout: float = 300.0) -> tuple[int, str]:
        """Exit status and stderr."""
        code = self.proc.wait(timeout=timeout)
        return code, self.log.read_text()


def one_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# --------------------------------------------------------------------------- one writer


def test_two_runs_with_one_output(span: list[str], job: JobInputs, tmp_path: Path) -> None:
    out = tmp_path / "data.h5"
    n = "2000"
    logs = tmp_path.parent / f"{tmp_path.name}-logs"
    logs.mkdir()
    runs = {
        seed: Run(
            logs / f"{seed}.err",
            "-q",
            "-n",
            n,
            "--rate",
            "1",
            "--seed",
            str(seed),
            "-o",
            str(out),
            *span,
        )
        for seed in (5, 6)
    }
    results = {seed: run.wait() for seed, run in runs.items()}
    assert sorted(code for code, _ in results.values()) == [0, 2], results
    (winner,) = [s for s, (code, _) in results.items() if code == 0]
    (loser,) = [s for s, (code, _) in results.items() if code == 2]
    line = one_line(results[loser][1])
    # Refused by the lock, or (if the first had already finished) by the existing output.
    assert LOCKED.match(line) or "output exists" in line, line
    data = read_dataset(out)
    assert data.config is not None and data.config.seed == winner
    ref = simulate_dataset(
        SimulationConfig(n_curves=int(n), seed=winner, rate_hz=1.0), job, tmp_path / "ref.h5"
    )
    assert (read_dataset(ref).counts == data.counts).all()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.h5", "ref.h5"]


def test_a_held_lock_refuses_the_command(span: list[str], tmp_path: Path) -> None:
    out = tmp_path / "data.h5"
    with output_lock(out):
        code, err = Run(
            tmp_path.parent / f"{tmp_path.name}.err", "-q", "-n", "8", "-o", str(out), *span
        ).wait()
        assert code == 2
        assert LOCKED.match(one_line(err)), err
        assert not out.exists()
    assert not (tmp_path / "data.h5.parts").exists()  # the lock's folder goes with it


def test_a_held_lock_refuses_the_library(job: JobInputs, tmp_path: Path) -> None:
    out = tmp_path / "data.h5"
    cfg = SimulationConfig(n_curves=4, seed=1, rate_hz=1.0)
    with output_lock(out), pytest.raises(InputError, match="another rsolc run is writing"):
        simulate_dataset(cfg, job, out)
    simulate_dataset(cfg, job, out)  # released: the next run goes ahead
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.h5"]


def test_the_lock_folder_must_be_a_folder(job: JobInputs, tmp_path: Path) -> None:
    out = tmp_path / "data.h5"
    (tmp_path / "data.h5.parts").write_text("not a folder")
    with pytest.raises(InputError, match="is not a folder"):
        simulate_dataset(SimulationConfig(n_curves=4, seed=1, rate_hz=1.0), job, out)


# --------------------------------------------------------------------------- signals


def workers_of(run: Run, count: int = 2) -> list[psutil.Process]:
    """The worker processes of a running simulate, once ``count`` of them exist."""
    parent = psutil.Process(run.proc.pid)
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and run.proc.poll() is None:
        kids = parent.children(recursive=True)
        if len(kids) >= count:
            return kids
        time.sleep(0.01)
    pytest.fail(f"simulate started no {count} workers: {run.log.read_text()}")


def alive(procs: list[psutil.Process], within_s: float) -> list[psutil.Process]:
    """The processes still running (not zombies) after up to ``within_s`` seconds."""
    deadline = time.monotonic() + within_s
    while True:
        left = []
        for p in procs:
            try:
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    left.append(p)
            except psutil.NoSuchProcess:
                pass
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.02)


@pytest.mark.parametrize(
    "sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT], ids=["SIGKILL", "SIGTERM", "SIGINT"]
)
def test_workers_stop_with_their_parent(
    sig: signal.Signals, span: list[str], tmp_path: Path
) -> None:
    out = tmp_path / "data.h5"
    parts = tmp_path / "data.h5.parts"
    run = Run(tmp_path.parent / f"{tmp_path.name}.err", *BIG, "-o", str(out), *span)
    kids = workers_of(run)
    try:
        first = parts / "shard-00000000.h5"
        deadline = time.monotonic() + 120.0
        while not first.exists() and run.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert run.proc.poll() is None, run.log.read_text()
        sent = time.monotonic()
        run.proc.send_signal(sig)  # to the parent alone
        code, err = run.wait(timeout=60)
        stopped_s = time.monotonic() - sent
        assert alive(kids, within_s=5.0) == [], "worker processes outlived their parent"
    finally:
        for p in alive(kids, within_s=0.0):  # this test's own processes, by id
            p.kill()
    assert not out.exists()
    shards = sorted(parts.glob("shard-*.h5"))
    assert 1 <= len(shards) < 16, "the queued shards ran after the signal"
    if sig == signal.SIGKILL:
        assert code == -signal.SIGKILL
        return
    # SIGINT (Ctrl-C) and SIGTERM: prompt, not after every queued shard.
    assert stopped_s < 10.0, stopped_s
    if sig == signal.SIGINT:
        assert code == 130
        one_line(err)
    else:
        assert code == 128 + signal.SIGTERM
        assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err
    assert not (parts / "lock").exists()  # released and removed on the way out
