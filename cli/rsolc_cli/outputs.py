"""What commands write: the one output check, and ``--json PATH|-``.

``--json`` means the same in every command: the JSON document goes to PATH
(atomically, through :func:`rsolc.reports.write_json`) or, with ``-``, to
standard output, which then holds that document alone (the readable lines
a command prints there are left out; progress and warnings stay on stderr).

Six commands (demo, mesh-info, fit-brdf, evaluate, classify, plot effect) once
had ``--json`` as a flag that printed the document. Their old command lines
keep their meaning (:class:`JsonCommand`): a bare ``--json`` (last, or before
another option) still prints it, with a deprecation warning on stderr; and a
``--json`` followed by a word is read as that bare flag followed by the word
as the command's argument when the command needs it as one (its required
arguments would be missing otherwise: ``rsolc mesh-info --json MESH``) or,
in a command taking any number of files (classify), when the word names an
existing file (``rsolc classify --json a.ecsv b.ecsv``): an existing file
is never taken for the output there. ``--json=PATH`` always names the
output. Whatever the spelling, an output is never one of the inputs:
:func:`check_outputs` is every command's one check of its outputs against
its inputs (their own, the shipped files they fall back on, and the files a
dataset or recording they read names).

Nothing here imports more than click at module level.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

if TYPE_CHECKING:
    from rsolc.fileio import InputPath

#: The ``--json`` target that means standard output.
STDOUT = "-"
#: The value a bare (deprecated) ``--json`` gets: a NUL, which no argument holds.
BARE = "\x00bare"
DEPRECATED_BARE = "rsolc: warning: --json without a value is deprecated; use --json -"


class JsonOption(click.Option):
    """``--json PATH|-``; ``legacy_flag``: the command once had ``--json`` as a flag."""

    def __init__(self, *args: Any, legacy_flag: bool = False, **kwargs: Any) -> None:
        if legacy_flag:
            kwargs.update(is_flag=False, flag_value=BARE, callback=_bare_is_stdout)
        super().__init__(*args, **kwargs)
        self.legacy_flag = legacy_flag

    def handle_parse_result(self, ctx: click.Context, opts: Any, args: list[Any]) -> Any:
        if self.legacy_flag and not isinstance(ctx.command, JsonCommand):
            raise RuntimeError(f"{ctx.command_path}: a legacy --json needs cls=JsonCommand")
        return super().handle_parse_result(ctx, opts, args)


def _bare_is_stdout(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    if value == BARE:
        click.echo(DEPRECATED_BARE, err=True)
        return STDOUT
    return value


class JsonCommand(click.Command):
    """A command whose ``--json`` was a flag: old command lines are read as before
    (module docstring) before click parses them."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        return super().parse_args(ctx, legacy_json_args(self, args))


def _option_like(token: str) -> bool:
    return token.startswith("-") and len(token) > 1


def legacy_json_args(command: click.Command, args: list[str]) -> list[str]:
    """``args`` with each ``--json WORD`` that an old command line meant as the
    flag followed by the argument WORD rewritten as ``--json=BARE WORD``."""
    valued: dict[str, int] = {}
    for p in command.params:
        if isinstance(p, click.Option) and not (p.is_flag or p.count or isinstance(p, JsonOption)):
            valued.update((name, p.nargs) for name in (*p.opts, *p.secondary_opts))
    arguments = [p for p in command.params if isinstance(p, click.Argument) and p.required]
    needed = sum(max(p.nargs, 1) for p in arguments)
    variadic = any(p.nargs < 0 for p in command.params if isinstance(p, click.Argument))
    out = list(args)
    positional = 0
    words: list[int] = []  # where a --json is followed by a word
    i = 0
    while i < len(out):
        token = out[i]
        if token == "--":
            positional += len(out) - i - 1
            break
        if token == "--json":
            follows = out[i + 1] if i + 1 < len(out) else None
            if follows is None or _option_like(follows):
                i += 1
                continue
            if follows != STDOUT:
                words.append(i)
            i += 2
            continue
        i += 1 + _values_taken(token, valued)
        if not _option_like(token):
            positional += 1
    for at in words:
        word = out[at + 1]
        if positional < needed or (variadic and os.path.lexists(word)):
            out[at] = f"--json={BARE}"
            positional += 1
    return out


def _values_taken(token: str, valued: dict[str, int]) -> int:
    """How many of the following tokens an option token takes as its value(s)."""
    if not _option_like(token) or "=" in token:
        return 0
    if token in valued:
        return valued[token]
    if token.startswith("--"):
        return 0
    # A cluster of short options: a valued one takes the rest, or the next token.
    for k, ch in enumerate(token[1:], start=2):
        if f"-{ch}" in valued:
            return valued[f"-{ch}"] if k == len(token) else 0
    return 0


def to_stdout(json_out: str | None) -> bool:
    """Whether the JSON document goes to standard output (``--json -``)."""
    return json_out == STDOUT


def readable(json_out: str | None) -> Callable[[str], None]:
    """How the readable lines are printed: on stdout, or not at all when stdout
    holds the JSON document."""
    if to_stdout(json_out):
        return lambda line: None
    return lambda line: click.echo(line)


def emit_json(obj: Any, json_out: str | None) -> None:
    """Write ``obj``'s JSON to ``--json``'s target (nothing without one), then say
    where unless it went to standard output."""
    if json_out is None:
        return
    from rsolc.reports import write_json

    write_json(obj, json_out)
    if not to_stdout(json_out):
        click.echo(f"wrote {json_out}")


def check_outputs(
    *outputs: str | Path | None,
    plot: str | Path | None = None,
    inputs: Iterable[InputPath] = (),
    overwrite: bool,
    directory: tuple[str | Path, Sequence[str]] | None = None,
) -> None:
    """The one output check of every command, before any work.

    Every output is writable, new (or ``overwrite``), distinct from the others
    and none of ``inputs``: compared by identity (device and inode, through
    symbolic and hard links; by resolved path for an input that is gone),
    which ``overwrite`` never overrides. ``plot``'s suffix is one matplotlib
    writes; ``directory`` is (DIR, NAMES): files the command always replaces
    in DIR (made if missing), checked the same way. None and the ``-`` of
    ``--json -`` are skipped; None inputs too.
    """
    from rsolc.fileio import (
        check_distinct_outputs,
        check_output,
        check_output_dir,
        check_plot_suffix,
    )

    inputs = tuple(inputs)
    files = [p for p in (*outputs, plot) if p is not None and str(p) != STDOUT]
    if directory is not None:
        folder, names = directory
        check_output_dir(folder, files=names, inputs=inputs)
        check_distinct_outputs(*(Path(folder) / name for name in names), *files)
    check_distinct_outputs(*files)
    for path in files:
        check_output(path, overwrite=overwrite, inputs=inputs)
    if plot is not None:
        check_plot_suffix(plot)


def shipped_data() -> tuple[Path, ...]:
    """The shipped files a command reads when not given others (TLE history,
    site, telescope, mesh and its material library, material table)."""
    from rsolc import paths

    mesh = paths.data_path(paths.DEFAULT_MESH)
    return (
        paths.data_path(paths.DEFAULT_TLE),
        paths.data_path(paths.DEFAULT_SITE),
        paths.data_path(paths.DEFAULT_TELESCOPE),
        paths.data_path(paths.DEFAULT_MATERIALS),
        mesh,
        mesh.with_suffix(".mtl"),
    )


def shipped_models() -> tuple[Path, ...]:
    """The shipped classifiers a command loads when given none, with the files
    beside each (.json, .npz)."""
    from rsolc import paths

    out: list[Path] = []
    for name in (paths.DEFAULT_MODEL, paths.FALLBACK_MODEL):
        model = paths.model_path(name)
        out += [model, model.with_name(model.name + ".json"), model.with_name(model.name + ".npz")]
    return tuple(out)


def dataset_inputs(dataset: str | Path) -> tuple[InputPath, ...]:
    """The files a dataset's attributes name as its inputs (``inputs``: TLE,
    site, ...); nothing when it cannot be read as one (its reader says why)."""
    from rsolc.errors import InputError
    from rsolc.fileio import NamedInput
    from rsolc.hdf5 import is_hdf5, open_hdf5, parse_json

    if not is_hdf5(dataset):
        return ()

    def fail(message: str) -> InputError:
        return InputError(message, path=dataset)

    try:
        with open_hdf5(dataset) as h:
            named = parse_json(str(h.attr("inputs", "{}")), fail)
    except InputError:
        return ()
    if not isinstance(named, dict):
        return ()
    return tuple(
        NamedInput(path, f"{dataset}: inputs.{key}")
        for key, path in named.items()
        if isinstance(path, str) and path
    )
