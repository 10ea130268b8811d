"""Light-curve and dataset figures (rsolc.plots.curves, rsolc.plots.dataset)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rsolc.dataset.store import dataset_curve
from rsolc.errors import InputError
from rsolc.plots.curves import plot_curve
from rsolc.plots.dataset import plot_dataset
from rsolc.recordings import read_recording, write_recording

from .test_recording import curve_meta, curve_series, write_fake_dataset
from .test_simulate import Engine, engine, job  # noqa: F401 - session fixtures

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def assert_figure(path: Path) -> None:
    head = path.read_bytes()[:8]
    if path.suffix == ".png":
        assert head == PNG_MAGIC
    else:
        assert head.startswith(b"%PDF")
    assert path.stat().st_size > 5000


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from rsolc.dataset.store import read_dataset

    return read_dataset(write_fake_dataset(tmp_path_factory.mktemp("ds") / "data.h5"))


@pytest.mark.parametrize("suffix", [".png", ".pdf"])
def test_plot_curve_from_a_dataset(tmp_path: Path, dataset: dict[str, Any], suffix: str) -> None:
    out = plot_curve(dataset_curve(dataset, 0), tmp_path / f"curve{suffix}", title="curve 0")
    assert out == tmp_path / f"curve{suffix}"
    assert_figure(out)


def test_plot_curve_from_files_and_dicts(tmp_path: Path, dataset: dict[str, Any]) -> None:
    ecsv = write_recording(tmp_path / "c.ecsv", curve_series(), curve_meta())
    assert_figure(plot_curve(read_recording(ecsv), tmp_path / "ecsv.png"))
    csv = tmp_path / "obs.csv"
    csv.write_text(
        "time,counts\n" + "".join(f"{i / 10},{100 + i}\n" for i in range(30)), encoding="utf-8"
    )
    assert_figure(plot_curve(read_recording(csv), tmp_path / "csv.png"))  # upper panel only
    row = {
        "time_s": dataset["time_s"],
        "counts": dataset["counts"][1],
        "meta": {"class": "inactive"},
    }
    row.update({k[len("series/") :]: v[1] for k, v in dataset.items() if k.startswith("series/")})
    assert_figure(plot_curve(row, tmp_path / "row.png"))
    gaps = dataset_curve(dataset, 2)
    gaps.counts[10:20] = np.nan
    gaps.series["magnitude"][:] = np.inf  # nothing reflected anywhere
    assert_figure(plot_curve(gaps, tmp_path / "gaps.png"))


@pytest.mark.parametrize("suffix", [".png", ".pdf"])
def test_plot_dataset(tmp_path: Path, dataset: dict[str, Any], suffix: str) -> None:
    out = plot_dataset(dataset, tmp_path / f"dataset{suffix}")
    assert_figure(out)


def test_plot_dataset_without_split_or_geometry(tmp_path: Path, dataset: dict[str, Any]) -> None:
    bare = {k: v for k, v in dataset.items() if k in ("labels", "counts", "time_s")}
    assert_figure(plot_dataset(bare, tmp_path / "bare.png"))


@pytest.mark.parametrize("name", ["plot.jpg", "plot"])
def test_wrong_suffix_is_an_input_error(tmp_path: Path, dataset: dict[str, Any], name: str) -> None:
    with pytest.raises(InputError, match=r"must end in \.png or \.pdf"):
        plot_curve(dataset_curve(dataset, 0), tmp_path / name)
    with pytest.raises(InputError, match=r"must end in \.png or \.pdf"):
        plot_dataset(dataset, tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_missing_output_directory_is_an_input_error(
    tmp_path: Path, dataset: dict[str, Any]
) -> None:
    with pytest.raises(InputError, match="output directory does not exist"):
        plot_dataset(dataset, tmp_path / "no" / "such.png")


def test_effect_comparison_figure_and_numbers(tmp_path: Path, engine: Engine) -> None:  # noqa: F811
    from rsolc.dataset.compare import compare_effects
    from rsolc.dataset.draws import SimulationConfig
    from rsolc.physics import parse_effects
    from rsolc.plots.effects import plot_effect_comparison

    state = {
        "catalog": engine.catalog,
        "model": engine.model,
        "telescope": engine.telescope,
        "site": engine.site,
    }
    cfg = SimulationConfig(n_curves=1, seed=3)
    cmp = compare_effects(2, cfg, state, parse_effects("scintillation:c_y=2"))
    # Scintillation changes the noise only: the same mean, a larger variance.
    np.testing.assert_array_equal(cmp.mean_with, cmp.mean_without)
    assert cmp.delta_chi2 == 0.0 and not np.array_equal(cmp.counts_with, cmp.counts_without)
    offset = compare_effects(2, cfg, state, parse_effects("time_offset:offset_s=0.5"))
    d = offset.normalised_difference
    assert offset.delta_chi2 == pytest.approx(float(np.nansum(d * d)))
    assert offset.delta_chi2 > 0 and offset.max_abs_normalised_difference > 0
    out = plot_effect_comparison(offset, tmp_path / "effect.png")
    assert_figure(out)
    with pytest.raises(InputError, match="name the effects"):
        compare_effects(2, cfg, state, ())
    with pytest.raises(InputError, match="fixed values"):
        compare_effects(2, cfg, state, parse_effects("scintillation:c_y=1..2"))
