"""One version: the package, the native module and the installed metadata agree."""

from __future__ import annotations

import importlib.metadata

import rsolc
from rsolc import _core
from rsolc._version import __version__


def test_one_version_everywhere() -> None:
    assert rsolc.__version__ == __version__
    assert _core.__version__ == __version__
    assert importlib.metadata.version("rsolc") == __version__
