"""Profiles and material tables: shipped files load, bad ones name the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from rsolc import InputError, load_material_table, load_site, load_telescope
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_SITE, DEFAULT_TELESCOPE, data_path


def test_shipped_profiles_load() -> None:
    tel = load_telescope(data_path(DEFAULT_TELESCOPE))
    site = load_site(data_path(DEFAULT_SITE))
    table = load_material_table(data_path(DEFAULT_MATERIALS))
    assert tel.aperture_m == pytest.approx(0.25)
    assert tel.to_core().adc_bits == 16
    assert site.latitude_deg == pytest.approx(33.7756)
    assert set(table.names) == {"white_paint", "aluminum", "solar_panel"}
    paint = table.materials[table.index("white_paint")]
    assert (paint.n, paint.k, paint.rho_v) == (1.99, 1.63, 0.08)


def _write(tmp_path: Path, text: str, name: str = "p.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _site_text(**override: object) -> str:
    values = {
        "latitude_deg": 33.0,
        "longitude_deg": -84.0,
        "height_m": 300.0,
        "r0_zenith_m": 0.05,
        "sky_brightness_mag_arcsec2": 18.0,
        "zenith_transmittance": 0.8,
    }
    values.update(override)
    return "[site]\n" + "".join(f"{k} = {v}\n" for k, v in values.items())


def test_site_latitude_outside_range_names_the_key(tmp_path: Path) -> None:
    p = _write(tmp_path, _site_text(latitude_deg=95.0))
    with pytest.raises(InputError, match=r"site\.latitude_deg: expected a number in \[-90, 90\]"):
        load_site(p)


def test_missing_key_names_it(tmp_path: Path) -> None:
    text = _site_text().replace("r0_zenith_m = 0.05\n", "")
    with pytest.raises(InputError, match=r"site\.r0_zenith_m: missing"):
        load_site(_write(tmp_path, text))


def test_unknown_key_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"site\.lattitude_deg: unknown key"):
        load_site(_write(tmp_path, _site_text(lattitude_deg=3.0)))


def test_wrong_type_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"site\.height_m: expected a number.*got 'high'"):
        load_site(_write(tmp_path, _site_text(height_m='"high"')))


def test_toml_syntax_error_gives_line_and_column(tmp_path: Path) -> None:
    p = _write(tmp_path, "[site]\nlatitude_deg = = 3\n")
    with pytest.raises(InputError) as err:
        load_site(p)
    assert str(err.value).startswith(f"{p}:2:")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read file"):
        load_telescope(tmp_path / "nope.toml")


def test_telescope_band_must_be_ordered(tmp_path: Path) -> None:
    text = data_path(DEFAULT_TELESCOPE).read_text(encoding="utf-8")
    text = text.replace("lambda_hi_m = 7.0e-7", "lambda_hi_m = 3.0e-7")
    with pytest.raises(InputError, match=r"telescope\.lambda_hi_m"):
        load_telescope(_write(tmp_path, text))


def test_material_refractive_index_must_be_positive(tmp_path: Path) -> None:
    text = data_path(DEFAULT_MATERIALS).read_text(encoding="utf-8").replace("n = 1.99", "n = 0.0")
    with pytest.raises(InputError, match=r"materials\.white_paint\.n: expected a number > 0"):
        load_material_table(_write(tmp_path, text))


def test_material_from_fit_json(tmp_path: Path) -> None:
    (tmp_path / "fit.json").write_text(
        '{"n": 2.0, "k": 1.0, "sigma": 0.1, "psi": 0.1, "omega": 0.1, "B": 0.5,'
        ' "rho_d": 0.1, "rho_v": 0.0, "rmse_pso": 0.1, "rmse_powell": 0.05}',
        encoding="utf-8",
    )
    table = load_material_table(_write(tmp_path, '[materials.fitted]\nfile = "fit.json"\n'))
    assert table.names == ("fitted",)
    assert table.materials[0].B == 0.5
