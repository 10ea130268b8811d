from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "data"
TEST_DATA = REPO / "tests" / "data"


@pytest.fixture
def repo() -> Path:
    return REPO


#: Spans of the shipped TLE history tried in turn for a small pass catalogue.
SPANS = (
    ("2015-09-01T00:00:00Z", "2015-12-01T00:00:00Z"),
    ("2015-06-01T00:00:00Z", "2016-06-01T00:00:00Z"),
)


def durations(job: object) -> np.ndarray:
    """Length of each pass of a job's catalogue, s."""
    from rsolc.geometry.catalog import PassCatalog

    cat = PassCatalog.load(job.passes)  # type: ignore[attr-defined]
    t = [cat.pass_arrays(i)["t_unix"] for i in range(cat.n_passes)]
    return np.array([float(x[-1] - x[0]) if len(x) > 1 else 0.0 for x in t])


@pytest.fixture(scope="session")
def span(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """--cache-dir, --start, --end of a span with >= 5 passes of >= 120 s
    (a pass catalogue cached once per session, shared by the CLI tests)."""
    from rsolc.dataset.jobs import prepare_job

    cache = tmp_path_factory.getbasetemp() / "rsolc-pass-cache"
    cache.mkdir(exist_ok=True)
    for start, end in SPANS:
        job = prepare_job(start=start, end=end, cache_dir=str(cache))
        if (durations(job) >= 120.0).sum() >= 5:
            return ["--cache-dir", str(cache), "--start", start, "--end", end]
    pytest.fail(f"no span in {SPANS} has 5 passes of 120 s")
