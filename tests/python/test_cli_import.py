"""The command line stays light: ``rsolc --help`` loads neither NumPy nor the
engine, and splitting the commands over modules lost none of them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

# Every command and group of the CLI, top level and under ``plot``.
COMMANDS = [
    "bench",
    "classify",
    "demo",
    "diagnose",
    "evaluate",
    "export-curve",
    "export-model",
    "fit-brdf",
    "fit-curve",
    "mesh-info",
    "plot",
    "simulate",
    "train",
]
PLOT_COMMANDS = ["brdf", "curve", "dataset", "effect"]

PROBE = """
import json, sys
import click
import rsolc_cli.main as m
m.cli.main(["--help"], standalone_mode=False)
plot = m.cli.commands["plot"]
print(json.dumps({
    "heavy": [name for name in ("numpy", "rsolc._core") if name in sys.modules],
    "commands": sorted(m.cli.commands),
    "plot": sorted(plot.commands) if isinstance(plot, click.Group) else None,
}))
"""


def probe() -> dict[str, object]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE],
        capture_output=True,
        text=True,
        check=True,
        env=dict(os.environ),
    )
    result: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def test_help_imports_neither_numpy_nor_the_engine() -> None:
    assert probe()["heavy"] == []


def test_every_command_is_registered() -> None:
    result = probe()
    assert result["commands"] == COMMANDS
    assert result["plot"] == PLOT_COMMANDS
