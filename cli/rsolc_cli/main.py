"""Entry point of the ``rsolc`` command: the root group and the error funnel.

The commands live one family per module (demo, simulate, fit_brdf,
fit_curve, diagnose, train, evaluate, classify, plot, bench) and are
registered here. Commands parse, call the library and print. Heavy
imports (numpy, the engine) happen inside the commands so that
``rsolc --help`` is instant.

Every error reaches the user through :func:`main` as one line on stderr
(docs/formats.md, "Errors and exit status"):

* 2: bad input the user can fix: :class:`rsolc.errors.InputError`, a bad
  option (click), the engine's ``InvalidArgument`` / ``MeshError``, an
  ``OSError`` (with the file it names) and ``MemoryError``;
* 70 (``EX_SOFTWARE``): any other exception, which is a bug: one line saying
  so; ``rsolc --debug`` or ``RSOLC_DEBUG=1`` re-raise every error with its
  full traceback instead;
* 130: interrupted (Ctrl-C). A closed stdout (``rsolc ... | head``) ends
  the run quietly with status 1 (click's own handling).
"""

from __future__ import annotations

import os
import sys
from typing import Any

import click

from rsolc._version import __version__
from rsolc_cli.bench import bench
from rsolc_cli.classify import classify
from rsolc_cli.demo import demo, mesh_info
from rsolc_cli.diagnose import diagnose_cmd
from rsolc_cli.evaluate import evaluate
from rsolc_cli.fit_brdf import fit_brdf
from rsolc_cli.fit_curve import fit_curve_cmd
from rsolc_cli.plot import plot
from rsolc_cli.simulate import export_curve_cmd, simulate
from rsolc_cli.train import export_model_cmd, train

#: Exit status of bad input (the user can fix it).
EXIT_INPUT = 2
#: Exit status of an unexpected exception (a bug): sysexits.h EX_SOFTWARE.
EXIT_INTERNAL = 70
#: Exit status after Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130

_debug = False


def _set_debug(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    global _debug
    _debug = _debug or value


def debug_enabled() -> bool:
    """Whether errors keep their traceback (``--debug`` or ``RSOLC_DEBUG`` set, not 0)."""
    return _debug or os.environ.get("RSOLC_DEBUG", "").strip() not in ("", "0")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rsolc")
@click.option(
    "--debug",
    is_flag=True,
    expose_value=False,
    is_eager=True,
    callback=_set_debug,
    help="Show the full traceback of any error (also: RSOLC_DEBUG=1).",
)
def cli() -> None:
    """Simulate, fit and diagnose ground-telescope light curves of satellites.

    \b
    Example:
      rsolc demo --curves 8 --seed 1
    """


cli.add_command(demo)
cli.add_command(mesh_info)
cli.add_command(fit_brdf)
cli.add_command(fit_curve_cmd)
cli.add_command(diagnose_cmd)
cli.add_command(simulate)
cli.add_command(export_curve_cmd)
cli.add_command(train)
cli.add_command(export_model_cmd)
cli.add_command(evaluate)
cli.add_command(classify)
cli.add_command(plot)
cli.add_command(bench)


#: Longest message printed: a value quoted from a damaged file may be megabytes.
MAX_MESSAGE_CHARS = 2000


def _one_line(text: str) -> str:
    """The text on one line: line breaks become spaces, other control characters
    are escaped (a quoted file cannot drive the terminal) and it is cut to
    MAX_MESSAGE_CHARS characters."""
    if "\n" in text or "\r" in text:
        text = " ".join(part.strip() for part in text.splitlines() if part.strip())
    if not text.isprintable():
        text = "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in text)
    if len(text) > MAX_MESSAGE_CHARS:
        cut = len(text) - MAX_MESSAGE_CHARS
        text = f"{text[:MAX_MESSAGE_CHARS]}... ({cut} more characters)"
    return text


def _engine_errors() -> tuple[type[BaseException], ...]:
    """The engine's error types, if the engine is loaded (else none can occur)."""
    core = sys.modules.get("rsolc._core")
    if core is None:
        return ()
    return tuple(
        t
        for t in (getattr(core, "InvalidArgument", None), getattr(core, "MeshError", None))
        if isinstance(t, type)
    )


def _os_error_line(exc: OSError) -> str:
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.filename is None:
        return f"rsolc: error: {_one_line(reason)}"
    where = os.fsdecode(exc.filename)
    if exc.filename2 is not None:
        where += f" -> {os.fsdecode(exc.filename2)}"
    return f"rsolc: error: {_one_line(where)}: {_one_line(reason)}"


def describe_error(exc: BaseException) -> tuple[int, str]:
    """The exit status and the one line an error becomes.

    Parameters
    ----------
    exc : BaseException
        What a command raised (not a click error, not an interrupt).

    Returns
    -------
    (int, str)
        The exit status (:data:`EXIT_INPUT` or :data:`EXIT_INTERNAL`) and the line.
    """
    from rsolc.errors import InputError

    if isinstance(exc, (InputError, *_engine_errors())):
        return EXIT_INPUT, f"rsolc: error: {_one_line(str(exc))}"
    if isinstance(exc, OSError):
        return EXIT_INPUT, _os_error_line(exc)
    if isinstance(exc, MemoryError):
        detail = f": {_one_line(str(exc))}" if str(exc) else ""
        return EXIT_INPUT, (
            f"rsolc: error: out of memory{detail} "
            "(the input or the options ask for more than this machine has)"
        )
    message = _one_line(str(exc)) or "(no message)"
    return EXIT_INTERNAL, (
        f"rsolc: internal error: {type(exc).__name__}: {message} "
        "(a bug; rerun with --debug or RSOLC_DEBUG=1 for the traceback)"
    )


def _run(argv: list[str] | None) -> Any:
    try:
        return cli.main(args=argv, prog_name="rsolc", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("rsolc: aborted", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except click.UsageError as exc:
        # One line, like every other error; the hint names the command's help.
        cmd = exc.ctx.command_path if exc.ctx is not None else "rsolc"
        message = _one_line(exc.format_message())
        click.echo(f"rsolc: error: {message} (see '{cmd} --help')", err=True)
        sys.exit(EXIT_INPUT)
    except click.ClickException as exc:
        click.echo(f"rsolc: error: {_one_line(exc.format_message())}", err=True)
        sys.exit(exc.exit_code)


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; every error becomes one line on stderr (exit statuses above)."""
    global _debug
    _debug = False  # set again by --debug; main may run more than once in a process
    try:
        _run(argv)
    except KeyboardInterrupt:
        click.echo("rsolc: interrupted", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except Exception as exc:
        if debug_enabled():
            raise
        status, line = describe_error(exc)
        click.echo(line, err=True)
        sys.exit(status)


if __name__ == "__main__":
    main()
