"""The one path by which errors reach the user.

Library code raises :class:`InputError` for anything the user can fix (a
bad file, a bad value); the CLI prints ``str(error)`` on one line and exits
with status 2. Anything else is a bug: the CLI prints one line saying so
and exits with status 70, or shows the traceback under ``rsolc --debug`` /
``RSOLC_DEBUG=1`` (rsolc_cli.main, docs/formats.md).
"""

from __future__ import annotations

from pathlib import Path


class RsolcError(Exception):
    """Base class of rsolc's own errors."""


class InputError(RsolcError, ValueError):
    """Bad input, with where it is: file, line, column, key.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    path : str or Path, optional
        The file the bad input came from.
    line, column : int, optional
        1-based position in that file.
    key : str, optional
        The configuration key (dotted) that holds the bad value.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        column: int | None = None,
        key: str | None = None,
    ) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        self.column = column
        self.key = key
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        key = f"{self.key}: " if self.key else ""
        return f"{where}{key}{self.message}"
