"""The public API end to end: mesh formats, observe(), the demo."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np
import pytest

from rsolc import (
    InputError,
    load_material_table,
    load_satellite,
    load_site,
    load_telescope,
    observe,
    reference,
)
from rsolc.attitude.maneuvers import Maneuver, to_mesh_frame
from rsolc.geometry.synthetic import overhead_pass
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, DEFAULT_SITE, DEFAULT_TELESCOPE, data_path

from .conftest import TEST_DATA

# A unit right tetrahedron, outward winding, vertices and faces.
TETRA_V = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
TETRA_AREA = 1.5 + np.sqrt(3) / 2


@pytest.fixture(scope="module")
def table():  # type: ignore[no-untyped-def]
    return load_material_table(data_path(DEFAULT_MATERIALS))


def _check_tetra(model) -> None:  # type: ignore[no-untyped-def]
    assert model.n_facets == 4
    assert model.areas.sum() == pytest.approx(TETRA_AREA, rel=1e-6)
    # Outward: each normal points away from the centroid of the solid.
    inside = np.array([0.25, 0.25, 0.25])
    assert np.all(np.sum((model.centroids - inside) * model.normals, axis=1) > 0)


def test_stl_with_default_material(tmp_path: Path, table) -> None:  # type: ignore[no-untyped-def]
    lines = ["solid t"]
    for f in TETRA_F:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {TETRA_V[i][0]} {TETRA_V[i][1]} {TETRA_V[i][2]}" for i in f]
        lines += ["endloop", "endfacet"]
    lines.append("endsolid t")
    p = tmp_path / "t.stl"
    p.write_text("\n".join(lines) + "\n", encoding="ascii")
    _check_tetra(load_satellite(p, table, default_material="aluminum"))
    # The shipped table names a default for faces that name none (aluminium) ...
    assert table.default_material == "aluminum"
    shipped = load_satellite(p, table)
    assert set(shipped.material_index.tolist()) == {table.index("aluminum")}
    # ... a table without one refuses them.
    import dataclasses

    with pytest.raises(InputError, match="is not in the material table"):
        load_satellite(p, dataclasses.replace(table, default_material=None))


def test_ply(tmp_path: Path, table) -> None:  # type: ignore[no-untyped-def]
    head = [
        "ply",
        "format ascii 1.0",
        "element vertex 4",
        "property float x",
        "property float y",
        "property float z",
        "element face 4",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    body = [" ".join(map(str, v)) for v in TETRA_V] + [f"3 {a} {b} {c}" for a, b, c in TETRA_F]
    p = tmp_path / "t.ply"
    p.write_text("\n".join(head + body) + "\n", encoding="ascii")
    _check_tetra(load_satellite(p, table, default_material="white_paint"))


def test_gltf_with_named_material(tmp_path: Path, table) -> None:  # type: ignore[no-untyped-def]
    verts = b"".join(struct.pack("<3f", *v) for v in TETRA_V)
    idx = b"".join(struct.pack("<3H", *f) for f in TETRA_F)
    buf = verts + idx
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "materials": [{"name": "solar_panel"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "buffers": [
            {
                "byteLength": len(buf),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode(),
            }
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(verts)},
            {"buffer": 0, "byteOffset": len(verts), "byteLength": len(idx)},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 4,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 1],
            },
            {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"},
        ],
    }
    p = tmp_path / "t.gltf"
    p.write_text(json.dumps(doc), encoding="utf-8")
    model = load_satellite(p, table)
    _check_tetra(model)
    assert set(model.material_index.tolist()) == {table.index("solar_panel")}


def test_degenerate_face_counted_through_the_api(tmp_path: Path) -> None:
    (tmp_path / "m.toml").write_text(
        "[materials.paint]\nn = 1.5\nk = 0\nsigma = 0.1\npsi = 0.1\nomega = 0.1\nB = 0.1\n"
        "rho_d = 0.1\nrho_v = 0\n",
        encoding="utf-8",
    )
    model = load_satellite(TEST_DATA / "degenerate.obj", tmp_path / "m.toml")
    assert (model.n_facets, model.dropped_faces) == (1, 1)


def test_shipped_cubesat_is_closed_and_outward(table) -> None:  # type: ignore[no-untyped-def]
    model = load_satellite(data_path(DEFAULT_MESH), table)
    assert model.n_facets >= 200
    # A closed surface's area vectors sum to zero.
    assert np.abs((model.normals * model.areas[:, None]).sum(axis=0)).max() < 1e-12
    assert model.area_by_material()["white_paint"] == pytest.approx(0.0025)
    assert np.all(np.sum(model.centroids * model.normals, axis=1) > 0)


def _observe_pass(maneuver: Maneuver, seed: int = 3):  # type: ignore[no-untyped-def]
    table = load_material_table(data_path(DEFAULT_MATERIALS))
    model = load_satellite(data_path(DEFAULT_MESH), table)
    tel = load_telescope(data_path(DEFAULT_TELESCOPE))
    site = load_site(data_path(DEFAULT_SITE))
    g = overhead_pass(max_elevation_deg=60.0)
    axis, r0 = np.array([0.0, 1.0, 0.0]), np.eye(3)
    sun = to_mesh_frame(maneuver, axis, r0, g.t_s, g.sun)
    obs = to_mesh_frame(maneuver, axis, r0, g.t_s, g.observer)
    res = observe(
        model,
        tel,
        site,
        sun,
        obs,
        g.range_km,
        90 - g.elevation_deg,
        angular_rate_deg_s=g.angular_rate_deg_s,
        seed=seed,
        curve_index=7,
    )
    return model, tel, site, g, sun, obs, res


def test_observe_matches_the_reference_chain() -> None:
    model, tel, site, g, sun, obs, res = _observe_pass(Maneuver("tumbling", omega0_deg_s=5.0))
    params = model.materials.parameters()
    intensity, area, proj = reference.reflected_intensity(
        model.normals, model.areas, model.material_index, params, sun, obs
    )
    np.testing.assert_allclose(res.intensity, intensity, rtol=1e-10, atol=0)
    np.testing.assert_allclose(res.material_area, area, rtol=1e-10, atol=1e-18)
    tel_map = {k: float(v) for k, v in tel.__dict__.items() if k != "name"}
    atm_map = {
        "r0_zenith_m": site.r0_zenith_m,
        "t_sun_k": site.t_sun_k,
        "sky_brightness_mag_arcsec2": site.sky_brightness_mag_arcsec2,
        "zenith_transmittance": site.zenith_transmittance,
    }
    chain = reference.expected_signal(
        intensity,
        g.range_km * 1e3,
        np.radians(90 - g.elevation_deg),
        np.radians(g.angular_rate_deg_s),
        proj,
        1.0,
        tel_map,
        atm_map,
    )
    np.testing.assert_allclose(res.electrons, chain["mean"], rtol=1e-10)
    np.testing.assert_allclose(res.snr, chain["snr"], rtol=1e-10)
    signal, _ = reference.digital_counts(
        chain["mean"], chain["variance"], 3, 7, tel.full_well_e, tel.adc_bits
    )
    np.testing.assert_allclose(res.signal_e, signal, rtol=1e-9)
    assert res.counts.min() >= 0
    assert res.counts.max() <= 2**tel.adc_bits - 1


def test_same_key_same_noise_other_key_other_noise() -> None:
    m = Maneuver("inactive")
    a = _observe_pass(m, seed=3)[-1]
    b = _observe_pass(m, seed=3)[-1]
    c = _observe_pass(m, seed=4)[-1]
    assert np.array_equal(a.counts, b.counts)
    assert not np.array_equal(a.counts, c.counts)
    assert np.array_equal(a.electrons, c.electrons)  # noise-free part is unchanged


def test_tumble_at_12_deg_s_has_a_30_s_period() -> None:
    # Paper Fig. 8a: a 12 deg/s tumble repeats every 30 s (a box: every 15 s
    # too, by symmetry); the noise-free signal's autocorrelation peaks there.
    res = _observe_pass(Maneuver("tumbling", omega0_deg_s=12.0))[-1]
    x = res.electrons - res.electrons.mean()
    ac = np.correlate(x, x, mode="full")[x.size - 1 :]
    lag = 100 + int(np.argmax(ac[100:400]))  # search 10-40 s at 10 Hz
    # The Sun and observer directions drift ~0.5 deg/s during the pass, which
    # shifts the apparent (synodic) period by a few per cent.
    assert abs(lag - 150) <= 5 or abs(lag - 300) <= 9, lag


def test_observe_rejects_bad_geometry(table) -> None:  # type: ignore[no-untyped-def]
    model = load_satellite(data_path(DEFAULT_MESH), table)
    tel = load_telescope(data_path(DEFAULT_TELESCOPE))
    site = load_site(data_path(DEFAULT_SITE))
    s = np.tile([0.0, 0.0, 1.0], (5, 1))
    with pytest.raises(InputError, match=r"observer_body must have shape \(5, 3\)"):
        observe(model, tel, site, s, s[:4], 800.0, 30.0)
    with pytest.raises(InputError, match="zenith_deg must be in"):
        observe(model, tel, site, s, s, 800.0, 95.0)
    with pytest.raises(InputError, match="non-zero"):
        observe(model, tel, site, np.zeros((5, 3)), s, 800.0, 30.0)


def test_mesh_material_names_map_through_the_tables_aliases(tmp_path: Path) -> None:
    # A CAD export names its material its own way (Blender: "Material").
    (tmp_path / "cad.mtl").write_text("newmtl Material\nKd 0.8 0.8 0.8\n", encoding="ascii")
    verts = "\n".join(f"v {x} {y} {z}" for x, y, z in TETRA_V)
    faces = "\n".join("f " + " ".join(str(i + 1) for i in f) for f in TETRA_F)
    mesh = tmp_path / "cad.obj"
    mesh.write_text(f"mtllib cad.mtl\n{verts}\nusemtl Material\n{faces}\n", encoding="ascii")
    shipped = load_material_table(data_path(DEFAULT_MATERIALS))
    model = load_satellite(mesh, shipped)
    assert set(model.material_index.tolist()) == {shipped.index("aluminum")}
    table = tmp_path / "t.toml"
    body = (data_path(DEFAULT_MATERIALS)).read_text(encoding="utf-8")
    table.write_text(body.replace('Material = "aluminum"', 'Material = "gold"'), encoding="utf-8")
    with pytest.raises(InputError, match=r"aliases\.Material.*'gold', which is not a material"):
        load_material_table(table)
    no_alias = tmp_path / "n.toml"
    no_alias.write_text(body.replace('Material = "aluminum"', ""), encoding="utf-8")
    with pytest.raises(InputError, match="material 'Material' is not in the material table"):
        load_satellite(mesh, load_material_table(no_alias))
