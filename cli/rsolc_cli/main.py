"""Entry point of the ``rsolc`` command: the root group and the error funnel.

The commands live one group per module (demo, simulate, fit, ml, plot) and
are registered here. Commands parse, call the library and print. Heavy
imports (numpy, the engine) happen inside the commands so that
``rsolc --help`` is instant. Every :class:`rsolc.errors.InputError` reaches
the user through :func:`main` as one line on stderr and exit status 2.
"""

from __future__ import annotations

import sys

import click

from rsolc._version import __version__
from rsolc_cli.demo import demo, mesh_info
from rsolc_cli.fit import fit_brdf
from rsolc_cli.ml import classify, evaluate, export_model_cmd, train
from rsolc_cli.plot import plot
from rsolc_cli.simulate import export_curve_cmd, simulate


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rsolc")
def cli() -> None:
    """Simulate, fit and diagnose ground-telescope light curves of satellites.

    \b
    Example:
      rsolc demo --curves 8 --seed 1
    """


cli.add_command(demo)
cli.add_command(mesh_info)
cli.add_command(fit_brdf)
cli.add_command(simulate)
cli.add_command(export_curve_cmd)
cli.add_command(train)
cli.add_command(export_model_cmd)
cli.add_command(evaluate)
cli.add_command(classify)
cli.add_command(plot)


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; user errors become one line on stderr and exit 2."""
    from rsolc.errors import InputError

    try:
        cli.main(args=argv, prog_name="rsolc", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("rsolc: aborted", err=True)
        sys.exit(130)
    except click.UsageError as exc:
        # One line, like every other error; the hint names the command's help.
        cmd = exc.ctx.command_path if exc.ctx is not None else "rsolc"
        click.echo(f"rsolc: error: {exc.format_message()} (see '{cmd} --help')", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        click.echo(f"rsolc: error: {exc.format_message()}", err=True)
        sys.exit(exc.exit_code)
    except InputError as exc:
        click.echo(f"rsolc: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("rsolc: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":
    main()
