"""Fuzzing the mesh readers (issue 24, part A): every file a mesh makes the loader
(assimp) open, and every count it declares, checked before the loader opens it
(rsolc.reflectance.mesh_files).

The hostile user's probes, each through the real CLI (``mesh-info MESH``; a few
through ``simulate``) in a subprocess under a 1 GiB address-space limit and a
timeout: exit status 2, exactly one stderr line with the expected words, no
traceback, no output left, within seconds (a FIFO named as a side file must not
hang). Then the same rules in process, case by case (at small caps where a cap
is the point), seeded mutations of a valid file of each format through the
loader in one child process (a crash would end it), and valid meshes of every
format, which must still load; the shipped meshes load with the facets the
loader alone gives.
"""

from __future__ import annotations

import base64
import json
import os
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rsolc import _core
from rsolc.errors import InputError
from rsolc.paths import DEFAULT_MATERIALS, data_path
from rsolc.reflectance import mesh_files
from rsolc.reflectance.materials import MaterialTable, load_material_table
from rsolc.reflectance.satellite import load_satellite

from .conftest import DATA, TEST_DATA
from .harness import child_env, deadline, limit_memory, run

MEMORY = 1 << 30  # RLIMIT_AS of the CLI runs, bytes
TIMEOUT_S = 60.0
FIFO_TIMEOUT_S = 15.0  # a side file that is a FIFO: refused at once, not read

# A unit right tetrahedron, outward winding.
TETRA_V = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
TETRA_AREA = 1.5 + np.sqrt(3) / 2


@pytest.fixture(scope="module")
def table() -> MaterialTable:
    return load_material_table(data_path(DEFAULT_MATERIALS))


# --------------------------------------------------------------------------- writers


def put(path: Path, data: bytes | str) -> Path:
    path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    return path


def obj_text(mtllib: str | None = "t.mtl") -> str:
    head = f"mtllib {mtllib}\n" if mtllib else ""
    body = "".join(f"v {x} {y} {z}\n" for x, y, z in TETRA_V)
    faces = "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in TETRA_F)
    return f"# tetrahedron\n{head}{body}usemtl aluminum\n{faces}"


def obj_pair(folder: Path, name: str = "t") -> Path:
    """``name.obj`` and the ``t.mtl`` it names."""
    put(folder / "t.mtl", "newmtl aluminum\nKd 0.8 0.8 0.8\nmap_Kd texture.png\n")
    return put(folder / f"{name}.obj", obj_text())


_PLY_HEAD = (
    "ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
    "property float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
)


def ply_ascii(faces: list[tuple[int, ...]] | None = None, verts: int = 4) -> str:
    rows: list[tuple[int, ...]] = list(TETRA_F) if faces is None else faces
    head = _PLY_HEAD.format(fmt="ascii", nv=verts, nf=len(rows))
    body = "".join(f"{x} {y} {z}\n" for x, y, z in TETRA_V[:verts])
    return head + body + "".join(f"{len(f)} {' '.join(map(str, f))}\n" for f in rows)


def ply_binary(
    faces: list[tuple[int, ...]] | None = None, endian: str = "<", verts: int = 4
) -> bytes:
    rows: list[tuple[int, ...]] = list(TETRA_F) if faces is None else faces
    fmt = "binary_little_endian" if endian == "<" else "binary_big_endian"
    head = _PLY_HEAD.format(fmt=fmt, nv=verts, nf=len(rows)).encode()
    body = b"".join(struct.pack(f"{endian}3f", *v) for v in TETRA_V[:verts])
    body += b"".join(struct.pack(f"{endian}B{len(f)}i", len(f), *f) for f in rows)
    return head + body


def stl_ascii() -> str:
    lines = ["solid t"]
    for f in TETRA_F:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {TETRA_V[i][0]} {TETRA_V[i][1]} {TETRA_V[i][2]}" for i in f]
        lines += ["endloop", "endfacet"]
    return "\n".join([*lines, "endsolid t"]) + "\n"


def stl_binary() -> bytes:
    rows = b"".join(
        struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *TETRA_V[i]) for i in f) + b"\0\0"
        for f in TETRA_F
    )
    return b"\0" * 80 + struct.pack("<I", len(TETRA_F)) + rows


def gltf_parts(uri: str | None = "t.bin") -> tuple[dict[str, Any], bytes]:
    """A glTF 2.0 document of the tetrahedron and its buffer (``uri`` None: a GLB's)."""
    verts = b"".join(struct.pack("<3f", *v) for v in TETRA_V)
    idx = b"".join(struct.pack("<3H", *f) for f in TETRA_F)
    buf = verts + idx
    buffer: dict[str, Any] = {"byteLength": len(buf)}
    if uri is not None:
        buffer["uri"] = uri
    doc: dict[str, Any] = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "materials": [{"name": "solar_panel"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "buffers": [buffer],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(verts)},
            {"buffer": 0, "byteOffset": len(verts), "byteLength": len(idx)},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"},
        ],
    }
    return doc, buf


def gltf_pair(folder: Path, doc: dict[str, Any] | None = None, name: str = "t") -> Path:
    """``name.gltf`` and its ``t.bin`` (``doc`` edited by the caller, or the tetrahedron)."""
    base, buf = gltf_parts()
    put(folder / "t.bin", buf)
    return put(folder / f"{name}.gltf", json.dumps(base if doc is None else doc))


def glb_bytes(
    doc: dict[str, Any] | None = None, body: bytes | None = None, *, version: int = 2
) -> bytes:
    base, buf = gltf_parts(uri=None)
    text = json.dumps(base if doc is None else doc).encode()
    text += b" " * (-len(text) % 4)
    body = buf if body is None else body
    body += b"\0" * (-len(body) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    chunks += struct.pack("<II", len(body), 0x004E4942) + body
    return b"glTF" + struct.pack("<II", version, 12 + len(chunks)) + chunks


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def outside(tmp_path: Path, name: str, data: bytes) -> Path:
    """A file beside the mesh's folder (``tmp_path/secret/name``): a side file
    that names it escapes the folder."""
    folder = tmp_path / "secret"
    folder.mkdir(exist_ok=True)
    return put(folder / name, data)


# --------------------------------------------------------------------------- CLI harness


def cli(
    *args: str | Path, cwd: Path, timeout: float = TIMEOUT_S
) -> subprocess.CompletedProcess[str]:
    """The real CLI in a subprocess, under the memory limit, within ``timeout``."""
    start = time.monotonic()
    res = run(*args, cwd=cwd, timeout=timeout, memory_bytes=MEMORY)
    assert time.monotonic() - start < timeout
    return res


def one_line_error(
    res: subprocess.CompletedProcess[str], *fragments: str, outputs: tuple[Path, ...] = ()
) -> str:
    """Exit 2, exactly one stderr line holding the fragments, no traceback, no outputs."""
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr[-2000:]
    line = lines[0]
    assert line.startswith("rsolc: error: ") and line.isprintable(), line
    for fragment in fragments:
        assert fragment in line, line
    for out in outputs:
        assert not out.exists(), out
        assert not list(out.parent.glob(f".{out.name}*")), "a temporary file was left"
    return line


# --------------------------------------------------------------------------- the probes

# name -> (writer of the mesh in a fresh folder, words of the error). Each is the
# hostile user's finding or one next to it.
Probe = Callable[[Path], Path]


def _glb_22(t: Path) -> Path:
    return put(t / "m.glb", b"glTF" + struct.pack("<IIII", 2, 22, 0xFFFFFFF0, 0x4E4F534A) + b"{}")


def _glb_bin_beyond(t: Path) -> Path:
    raw = bytearray(glb_bytes())
    at = 20 + struct.unpack_from("<I", raw, 12)[0]
    struct.pack_into("<I", raw, at, 1 << 31)  # the BIN chunk's length
    return put(t / "m.glb", bytes(raw))


def _glb_total(t: Path) -> Path:
    raw = bytearray(glb_bytes())
    struct.pack_into("<I", raw, 8, 0xFFFFFFFF)
    return put(t / "m.glb", bytes(raw))


def _gltf_uri(uri: str) -> Callable[[Path], Path]:
    def write(t: Path) -> Path:
        doc, _ = gltf_parts(uri)
        return gltf_pair(t, doc)

    return write


def _gltf_fifo(t: Path) -> Path:
    fifo(t / "pipe.bin")
    return _gltf_uri("pipe.bin")(t)


def _gltf_4gb(t: Path) -> Path:
    doc, buf = gltf_parts("big.bin")
    with (t / "big.bin").open("wb") as f:
        f.write(buf)
        f.truncate(4 * 2**30 - 4)  # sparse: 4 GB on no disk
    doc["buffers"][0]["byteLength"] = 4 * 2**30 - 4
    return gltf_pair(t, doc)


def _gltf_dotdot(t: Path) -> Path:
    outside(t.parent, "t.bin", gltf_parts()[1])
    return _gltf_uri("../secret/t.bin")(t)


def _gltf_symlink(t: Path) -> Path:
    secret = outside(t.parent, "t.bin", gltf_parts()[1])
    (t / "link.bin").symlink_to(secret)
    return _gltf_uri("link.bin")(t)


def _gltf_image_fifo(t: Path) -> Path:
    doc, _ = gltf_parts()
    fifo(t / "tex.png")
    doc["images"] = [{"uri": "tex.png"}]
    return gltf_pair(t, doc)


def _gltf_dag(t: Path) -> Path:
    doc, _ = gltf_parts()
    doc["nodes"] = [{"children": [k + 1, k + 1]} for k in range(24)] + [{"mesh": 0}]
    return gltf_pair(t, doc)


def _gltf_count(t: Path) -> Path:
    doc, _ = gltf_parts()
    doc["accessors"][0]["count"] = 10**9
    return gltf_pair(t, doc)


def _gltf_view(t: Path) -> Path:
    doc, _ = gltf_parts()
    doc["bufferViews"][1]["byteLength"] = 2**31
    return gltf_pair(t, doc)


def _obj_degenerate(t: Path) -> Path:
    """100 MB: 12.5 million faces on 3 vertices (3.95 GB in the loader)."""
    path = t / "m.obj"
    with path.open("wb") as f:
        f.write(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n")
        block = b"f 1 2 3\n" * 125_000
        for _ in range(100):
            f.write(block)
    return path


def _obj_zeros(t: Path) -> Path:
    return put(t / "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + b"0" * 500_000 + b"3\n")


def _obj_bom(t: Path) -> Path:
    put(t / "t.mtl", "newmtl aluminum\n")
    return put(t / "m.obj", b"\xef\xbb\xbf" + obj_text().split("\n", 1)[1].encode())


def _obj_mtllib(name: str) -> Callable[[Path], Path]:
    def write(t: Path) -> Path:
        return put(t / "m.obj", obj_text(name))

    return write


def _obj_mtllib_fifo(t: Path) -> Path:
    fifo(t / "lib.mtl")
    return _obj_mtllib("lib.mtl")(t)


def _obj_mtllib_escape(t: Path) -> Path:
    outside(t.parent, "x.mtl", b"newmtl aluminum\n")
    return _obj_mtllib("../../" + t.parent.name + "/secret/x.mtl")(t)


def _obj_mtl_big(t: Path) -> Path:
    with (t / "big.mtl").open("wb") as f:
        f.write(b"newmtl aluminum\n")
        f.truncate(300 * 2**20)  # sparse, over the 256 MiB limit
    return _obj_mtllib("big.mtl")(t)


def _obj_mtl_materials(t: Path) -> Path:
    put(t / "many.mtl", b"".join(b"newmtl m%d\n" % k for k in range(20_000)))
    return _obj_mtllib("many.mtl")(t)


def _ply_vertices(t: Path) -> Path:
    text = ply_ascii().replace("element vertex 4", "element vertex 1000000000000")
    return put(t / "m.ply", text)


def _ply_index(t: Path) -> Path:
    return put(t / "m.ply", ply_ascii([(0, 1, 100_000)], verts=3))


def _ply_binary_index(t: Path) -> Path:
    return put(t / "m.ply", ply_binary([(0, 1, 2), (0, 1, 2**30)], verts=3))


def _ply_list(t: Path) -> Path:
    text = ply_ascii([(0, 1, 2)], verts=3).replace("3 0 1 2", "4000000000 0 1 2")
    return put(t / "m.ply", text.replace("list uchar int", "list uint int"))


def _ply_binary_list(t: Path) -> Path:
    raw = ply_binary([(0, 1, 2)], verts=3).replace(b"list uchar int", b"list uint int")
    return put(t / "m.ply", raw[:-13] + struct.pack("<I3i", 2**32 - 1, 0, 1, 2))


def _stl_declared(t: Path) -> Path:
    return put(t / "m.stl", b"\0" * 80 + struct.pack("<I", 4_000_000_000))


def _stl_over_cap(t: Path) -> Path:
    n = mesh_files.limits.MAX_FACES + 1
    with (t / "m.stl").open("wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", n))
        f.truncate(84 + 50 * n)  # sparse
    return t / "m.stl"


PROBES: dict[str, tuple[Probe, tuple[str, ...]]] = {
    "glb 22 bytes declaring 4 GB": (_glb_22, ("JSON chunk declares 4,294,967,280 bytes",)),
    "glb BIN chunk beyond the file": (_glb_bin_beyond, ("BIN chunk declares",)),
    "glb total length": (_glb_total, ("header declares 4,294,967,295 bytes",)),
    "gltf buffer a FIFO": (_gltf_fifo, ("buffers[0].uri", "FIFO")),
    "gltf buffer a 4 GB file": (_gltf_4gb, ("buffers[0].uri", "too large: 4096 MiB")),
    "gltf buffer ../": (_gltf_dotdot, ("buffers[0].uri", "outside the mesh's folder")),
    "gltf buffer absolute": (_gltf_uri("/etc/passwd"), ("absolute path",)),
    "gltf buffer symlink out": (_gltf_symlink, ("'link.bin'", "outside the mesh's folder")),
    "gltf buffer missing": (_gltf_uri("gone.bin"), ("buffers[0].uri", "'gone.bin': not found")),
    "gltf image a FIFO": (_gltf_image_fifo, ("images[0].uri", "FIFO")),
    "gltf 2^24 node instances": (_gltf_dag, ("node instances; the cap is 100,000",)),
    "gltf accessor count": (_gltf_count, ("accessors[0]", "bufferView 0 holds 48")),
    "gltf view beyond its buffer": (_gltf_view, ("bufferViews[1]", "of buffer 0")),
    "obj 12.5 M faces on 3 vertices": (
        _obj_degenerate,
        ("12,500,000 faces; the cap is 2,000,000",),
    ),
    "obj 500k leading zeros": (_obj_zeros, (":4:", "not a face corner")),
    "obj utf-8 bom": (_obj_bom, (":1:", "starts with a UTF-8 byte-order mark: save it without")),
    "obj mtllib a FIFO": (_obj_mtllib_fifo, (":2:", "'lib.mtl'", "FIFO")),
    "obj mtllib ../../": (_obj_mtllib_escape, (":2:", "outside the mesh's folder")),
    "obj mtllib absolute": (_obj_mtllib("/etc/passwd"), (":2:", "absolute path")),
    "obj mtllib missing": (_obj_mtllib("gone.mtl"), (":2:", "'gone.mtl': not found")),
    "obj mtllib too large": (_obj_mtl_big, (":2:", "too large: 300 MiB")),
    "obj mtl 20k materials": (_obj_mtl_materials, ("20,000 materials; the cap is 1,000",)),
    "ply 1e12 vertices": (_ply_vertices, (":3:", "1,000,000,000,000 vertices; the cap")),
    "ply ascii face index": (_ply_index, ("face vertex 100000 is outside 0..2",)),
    "ply binary face index": (_ply_binary_index, ("face 1 names a vertex outside 0..2",)),
    "ply ascii list of 4e9": (_ply_list, ("a list of 4,000,000,000 values",)),
    "ply binary list of 4e9": (_ply_binary_list, ("past the end of the file",)),
    "stl declaring 4e9 facets": (_stl_declared, ("not an STL file",)),
    "stl over the face cap": (_stl_over_cap, ("2,000,001 faces; the cap is 2,000,000",)),
    "unsupported format": (lambda t: put(t / "m.dae", "<COLLADA/>"), ("unsupported mesh",)),
}


@pytest.mark.parametrize("name", sorted(PROBES))
def test_cli_mesh_info_refuses(tmp_path: Path, name: str) -> None:
    write, fragments = PROBES[name]
    folder = tmp_path / "mesh"
    folder.mkdir()
    mesh = write(folder)
    out = tmp_path / "info.json"
    timeout = FIFO_TIMEOUT_S if "FIFO" in name else TIMEOUT_S
    res = cli("mesh-info", mesh, "--json", out, cwd=tmp_path, timeout=timeout)
    one_line_error(res, str(mesh), *fragments, outputs=(out,))


@pytest.mark.parametrize(
    "name", ["glb 22 bytes declaring 4 GB", "gltf buffer a FIFO", "obj mtllib ../../"]
)
def test_cli_simulate_refuses_before_any_work(tmp_path: Path, name: str) -> None:
    write, fragments = PROBES[name]
    folder = tmp_path / "mesh"
    folder.mkdir()
    mesh = write(folder)
    out = tmp_path / "d.h5"
    res = cli(
        "simulate", "-n", "2", "-q", "--mesh", mesh, "-o", out, cwd=tmp_path, timeout=FIFO_TIMEOUT_S
    )
    one_line_error(res, str(mesh), *fragments, outputs=(out, Path(f"{out}.parts")))


def test_cli_valid_meshes_load(tmp_path: Path) -> None:
    """One valid mesh of each format through mesh-info (the same tetrahedron)."""
    meshes = [
        obj_pair(tmp_path),
        put(tmp_path / "t.ply", ply_binary()),
        put(tmp_path / "a.stl", stl_ascii()),
        gltf_pair(tmp_path),
        put(tmp_path / "t.glb", glb_bytes()),
    ]
    for mesh in meshes:
        res = cli("mesh-info", mesh, "--json", "-", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        info = json.loads(res.stdout)
        assert info["facets"] == 4, (mesh, info)
        assert info["total_area_m2"] == pytest.approx(TETRA_AREA, rel=1e-6)


# --------------------------------------------------------------------------- in process


def refused(mesh: Path, *fragments: str, table: MaterialTable | None = None) -> str:
    """The one-line InputError loading ``mesh`` raises, holding every fragment."""
    with deadline(20.0), pytest.raises(InputError) as info:
        load_satellite(mesh, table or load_material_table(data_path(DEFAULT_MATERIALS)))
    message = str(info.value)
    assert len(message.splitlines()) == 1 and message.isprintable(), message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_paths_the_loader_cannot_take(tmp_path: Path) -> None:
    odd = Path(os.fsdecode(bytes(tmp_path) + b"/m\xff.obj"))
    odd.write_bytes(obj_text(None).encode())
    refused(odd, "not UTF-8 text: rename it")
    refused(put(tmp_path / "a\\b.obj", obj_text(None)), "backslash in the mesh's file name")


def test_glb_header_and_chunks(tmp_path: Path) -> None:
    good = glb_bytes()
    refused(put(tmp_path / "v1.glb", glb_bytes(version=1)), "GLB version 1")
    refused(put(tmp_path / "short.glb", good[:19]), "20-byte header")
    refused(put(tmp_path / "magic.glb", b"glTX" + good[4:]), "does not start with 'glTF'")
    refused(put(tmp_path / "cut.glb", good[:-8]), "header declares")
    raw = bytearray(good)
    struct.pack_into("<I", raw, 16, 0x004E4942)  # the first chunk a BIN chunk
    refused(put(tmp_path / "order.glb", bytes(raw)), "first chunk is not its JSON chunk")
    text = b"{not json".ljust(12)
    bad = b"glTF" + struct.pack("<III", 2, 20 + len(text), len(text)) + b"JSON" + text
    refused(put(tmp_path / "json.glb", bad), "invalid glTF JSON")
    doc, _ = gltf_parts(uri=None)
    doc["buffers"][0]["byteLength"] = 10_000
    refused(put(tmp_path / "body.glb", glb_bytes(doc)), "the GLB's BIN chunk holds 72")
    no_body = bytes(good[: 20 + struct.unpack_from("<I", good, 12)[0]])
    no_body = no_body[:8] + struct.pack("<I", len(no_body)) + no_body[12:]
    refused(put(tmp_path / "nobody.glb", no_body), "buffers[0]", "without a uri")


def test_gltf_json_limits(tmp_path: Path) -> None:
    doc, _ = gltf_parts()
    doc["extras"] = [0] * (mesh_files.limits.MAX_JSON_TOKENS + 1)
    refused(gltf_pair(tmp_path, doc, "tokens"), "tokens; the cap is 4,000,000")
    doc, _ = gltf_parts()
    doc["asset"]["version"] = "1.0"
    refused(gltf_pair(tmp_path, doc, "v1"), "asset.version", "rsolc reads glTF 2.0")
    doc, _ = gltf_parts()
    doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    refused(gltf_pair(tmp_path, doc, "draco"), "Draco")
    doc, _ = gltf_parts()
    doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1000000"] = 0
    refused(gltf_pair(tmp_path, doc, "tc"), "TEXCOORD_1000000", "not an attribute")
    doc, _ = gltf_parts()
    doc["accessors"][1]["count"] = 12.0
    refused(gltf_pair(tmp_path, doc, "float"), "accessors[1].count", "not a whole number")
    doc, _ = gltf_parts()
    doc["accessors"][0]["componentType"] = 5130
    refused(gltf_pair(tmp_path, doc, "ctype"), "componentType")
    put(tmp_path / "nan.gltf", json.dumps(gltf_parts()[0]).replace('"count": 4', '"count": NaN'))
    refused(tmp_path / "nan.gltf", "invalid glTF JSON")


def test_gltf_side_files(tmp_path: Path) -> None:
    (tmp_path / "dir.bin").mkdir()
    doc, buf = gltf_parts("dir.bin")
    refused(gltf_pair(tmp_path, doc, "dir"), "buffers[0].uri", "a directory, not a file")
    doc, _ = gltf_parts("sub\\t.bin")
    refused(gltf_pair(tmp_path, doc, "bs"), "backslash")
    doc, _ = gltf_parts("")
    refused(gltf_pair(tmp_path, doc, "empty"), "an empty file name")
    doc, _ = gltf_parts()
    doc["buffers"][0]["byteLength"] = 10_000
    refused(gltf_pair(tmp_path, doc, "short"), "byteLength 10,000 but the file 't.bin' holds 72")
    uri = "data:application/octet-stream;base64," + base64.b64encode(buf[:-2]).decode()
    doc, _ = gltf_parts(uri)
    refused(gltf_pair(tmp_path, doc, "data"), "the data: URI holds 70 bytes; byteLength says 72")
    doc, _ = gltf_parts("data:application/octet-stream;base64,abc")
    refused(gltf_pair(tmp_path, doc, "b64"), "not base64")
    outside(tmp_path, "tex.png", b"png")
    doc, _ = gltf_parts()
    doc["images"] = [{"uri": "../secret/tex.png"}]
    refused(gltf_pair(tmp_path, doc, "img"), "images[0].uri", "outside the mesh's folder")
    # The same buffer file named 8 times over the budget of what is read.
    with (tmp_path / "t.bin").open("r+b") as f:
        f.truncate(40 * 2**20)
    doc, _ = gltf_parts()
    doc["buffers"] = [{"uri": "t.bin", "byteLength": 40 * 2**20}] * 8
    refused(put(tmp_path / "many.gltf", json.dumps(doc)), "the limit is 256 MiB")


def _instanced(folder: Path, faces: int, nodes: int) -> Path:
    """A mesh of ``faces`` triangles (on the tetrahedron's vertices) that
    ``nodes`` nodes instance."""
    doc, buf = gltf_parts("i.bin")
    idx = np.resize(np.array(TETRA_F, dtype="<u2").ravel(), 3 * faces).tobytes()
    put(folder / "i.bin", buf[:48] + idx)
    doc["buffers"][0]["byteLength"] = 48 + len(idx)
    doc["bufferViews"][1]["byteLength"] = len(idx)
    doc["accessors"][1]["count"] = 3 * faces
    doc["nodes"] = [{"children": list(range(1, nodes + 1))}] + [{"mesh": 0}] * nodes
    return put(folder / f"i{nodes}.gltf", json.dumps(doc))


def test_gltf_structure(tmp_path: Path) -> None:
    doc, _ = gltf_parts()
    doc["nodes"] = [{"children": [1]}, {"children": [0], "mesh": 0}]
    refused(gltf_pair(tmp_path, doc, "cycle"), "its own ancestor")
    depth = mesh_files.limits.MAX_NODE_DEPTH + 1
    doc, _ = gltf_parts()
    doc["nodes"] = [{"children": [k + 1]} for k in range(depth - 1)] + [{"mesh": 0}]
    refused(gltf_pair(tmp_path, doc, "deep"), "more than 64 levels deep")
    doc, _ = gltf_parts()
    doc["nodes"] = [{"children": [1] * 600_000}, {"mesh": 0}]
    refused(gltf_pair(tmp_path, doc, "wide"), "node instances; the cap is 100,000")
    refused(_instanced(tmp_path, 1000, 2001), "2,001,000 faces; the cap is 2,000,000")
    mesh_files.check_mesh_file(_instanced(tmp_path, 1000, 2000))
    doc, _ = gltf_parts()
    del doc["scenes"]
    refused(gltf_pair(tmp_path, doc, "noscene"), "no scene")
    doc, _ = gltf_parts()
    doc["nodes"][0]["children"] = [7]
    refused(gltf_pair(tmp_path, doc, "child"), "nodes[0].children[0]", "names no node")
    doc, _ = gltf_parts()
    doc["meshes"][0]["primitives"] = [doc["meshes"][0]["primitives"][0]] * 10_001
    refused(gltf_pair(tmp_path, doc, "prims"), "10,001 primitives; the cap is 10,000")
    doc, _ = gltf_parts()
    doc["accessors"][0]["sparse"] = {
        "count": 5,
        "indices": {"bufferView": 1, "componentType": 5123},
        "values": {"bufferView": 0},
    }
    refused(gltf_pair(tmp_path, doc, "sparse"), "5 sparse values for 4 elements")


def test_gltf_decoded_bytes_count_every_reference(tmp_path: Path) -> None:
    """One accessor named by many primitives is decoded once per primitive."""
    n = 1_000_000
    doc, _ = gltf_parts()
    doc["buffers"] = [{"uri": "big.bin", "byteLength": 12 * n}]
    doc["bufferViews"] = [{"buffer": 0, "byteLength": 12 * n}]
    doc["accessors"] = [{"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3"}]
    doc["meshes"] = [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 0}}] * 6}]
    with (tmp_path / "big.bin").open("wb") as f:
        f.truncate(12 * n)
    doc["meshes"] = [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 0}}] * 7}]
    refused(put(tmp_path / "v.gltf", json.dumps(doc)), "7,000,000 vertices; the cap is 6,000,000")
    wide = {"POSITION": 0, "NORMAL": 0, **{f"TEXCOORD_{k}": 0 for k in range(8)}}
    prims = [{"attributes": {"POSITION": 0, "NORMAL": 0}}] * 4
    doc["meshes"] = [{"primitives": [{"attributes": wide}, *prims]}]
    summary = mesh_files.check_mesh_file(put(tmp_path / "e.gltf", json.dumps(doc)))
    assert summary.decoded_bytes == 12 * n * (10 + 2 * 4)  # 216 MB from a 12 MB buffer
    doc["meshes"][0]["primitives"].append({"attributes": wide})
    refused(put(tmp_path / "f.gltf", json.dumps(doc)), "decode to 320.4 MiB", "256 MiB")


def test_obj_text_rules(tmp_path: Path) -> None:
    base = obj_text(None)
    refused(put(tmp_path / "cont.obj", base + "f 1 2 \\\n3\n"), "line continuation")
    refused(put(tmp_path / "cr.obj", base.replace("\n", "\r", 1)), ":1:", "carriage return")
    refused(put(tmp_path / "ff.obj", base + "# x\fv nan 0 0\n"), "form feed")
    refused(put(tmp_path / "long.obj", base + "#" + "x" * (2 << 20) + "\n"), "longer than 1 MiB")
    refused(put(tmp_path / "plus.obj", base + "f +1 2 3\n"), "'+1'")
    refused(put(tmp_path / "zero.obj", base + "f 0 1 2\n"), "'0'")
    refused(put(tmp_path / "ten.obj", base + "f 1 2 1234567890\n"), "'1234567890'")
    refused(put(tmp_path / "minus.obj", base + "f 1 2 3-4\n"), "'3-4'")
    refused(put(tmp_path / "vnan.obj", base + "v nan 0 0\n"), "vertex coordinate nan")
    refused(put(tmp_path / "vbig.obj", base + "v 0 0 2e4\n"), "vertex coordinate 2e4")
    parts = "".join(f"o p{k}\n" for k in range(mesh_files.limits.MAX_PARTS + 1))
    refused(put(tmp_path / "parts.obj", base + parts), "10,002 parts", "the cap is 10,000")
    # An MTL that names textures: never opened by the loader, so not checked.
    put(tmp_path / "t.mtl", "newmtl aluminum\nmap_Kd /dev/zero\nmap_Bump ../../x.png\n")
    assert load_satellite(put(tmp_path / "tex.obj", obj_text()), _table()).n_facets == 4
    put(tmp_path / "u16.mtl", "newmtl aluminum\n".encode("utf-16"))
    refused(put(tmp_path / "u16.obj", obj_text("u16.mtl")), ":2:", "UTF-16")


def _table() -> MaterialTable:
    return load_material_table(data_path(DEFAULT_MATERIALS))


def test_obj_bom(tmp_path: Path, table: MaterialTable) -> None:
    """A byte-order mark before a comment (the loader skips that line) loads;
    before a line the loader reads, it is refused."""
    put(tmp_path / "t.mtl", "\ufeffnewmtl aluminum\n")  # the loader strips it in an MTL
    plain = load_satellite(put(tmp_path / "plain.obj", obj_text()), table)
    bom = load_satellite(put(tmp_path / "bom.obj", b"\xef\xbb\xbf" + obj_text().encode()), table)
    np.testing.assert_array_equal(plain.corners, bom.corners)
    assert set(bom.material_index.tolist()) == {table.index("aluminum")}
    no_comment = b"\xef\xbb\xbf" + obj_text().split("\n", 1)[1].encode()
    refused(put(tmp_path / "v.obj", no_comment), ":1:", "byte-order mark: save it without")


def test_ply_rules(tmp_path: Path) -> None:
    good = ply_ascii()
    cut = good.rsplit("\n", 3)[0] + "\n"
    refused(put(tmp_path / "lines.ply", cut), "declares 8 element lines; the file holds 6")
    refused(put(tmp_path / "blank.ply", good.replace("\n0.0 1.0", "\n\n0.0 1.0")), "blank line")
    refused(put(tmp_path / "head.ply", good.replace("end_header", "end")), "end_header")
    refused(put(tmp_path / "fmt.ply", good.replace("ascii 1.0", "text 1.0")), ":2:")
    refused(put(tmp_path / "two.ply", ply_ascii([(0, 1)])), "a face of 2 vertices")
    refused(put(tmp_path / "neg.ply", good.replace("3 0 2 1", "3 0 -2 1")), "index -2")
    strips = good.replace("element face", "element tristrips")
    refused(put(tmp_path / "strip.ply", strips), "tristrips")
    noz = good.replace("property float z\n", "")
    refused(put(tmp_path / "noz.ply", noz), "x, y and z")
    edges = good.replace("end_header", "element edge 2000000\nproperty int a\nend_header")
    refused(put(tmp_path / "edges.ply", edges), "other than vertex and face hold 2,000,000")
    raw = ply_binary()
    refused(put(tmp_path / "cut.ply", raw[:-5]), "past the end of the file")
    refused(put(tmp_path / "vcut.ply", raw[: raw.index(b"end_header") + 20]), "bytes left")
    crlf = raw.replace(b"\n", b"\r\n", 3)
    refused(put(tmp_path / "crlf.ply", crlf), "\\n alone")


def test_stl_rules(tmp_path: Path) -> None:
    refused(put(tmp_path / "short.stl", b"solid"), "not an STL file")
    refused(put(tmp_path / "bin.stl", stl_binary()[:-1]), "not an STL file")
    high = stl_ascii().encode() + b"\xff" * 600
    refused(put(tmp_path / "hi.stl", b"solid x\n" + b"\xff" * 600 + high), "above 127")
    many = b"solid x\n" + b"facet\n" * (mesh_files.limits.MAX_FACES + 1) + b"endsolid x\n"
    refused(put(tmp_path / "facets.stl", many), "2,000,001 faces")


@pytest.mark.parametrize(
    ("cap", "value", "writer"),
    [
        ("MAX_FACES", 4, lambda t: obj_pair(t)),
        ("MAX_FACES", 4, lambda t: put(t / "t.ply", ply_binary())),
        ("MAX_FACES", 4, lambda t: put(t / "t.ply", ply_ascii())),
        ("MAX_FACES", 4, lambda t: put(t / "t.stl", stl_binary())),
        ("MAX_FACES", 4, lambda t: put(t / "t.stl", stl_ascii())),
        ("MAX_FACES", 4, lambda t: gltf_pair(t)),
        ("MAX_FACES", 4, lambda t: put(t / "t.glb", glb_bytes())),
        ("MAX_VERTICES", 4, lambda t: obj_pair(t)),
        ("MAX_VERTICES", 4, lambda t: put(t / "t.ply", ply_ascii())),
        ("MAX_VERTICES", 12, lambda t: put(t / "t.stl", stl_binary())),
        ("MAX_VERTICES", 4, lambda t: gltf_pair(t)),
        ("MAX_MATERIALS", 1, lambda t: obj_pair(t)),
        ("MAX_MATERIALS", 1, lambda t: gltf_pair(t)),
    ],
)
def test_caps_are_inclusive(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cap: str, value: int, writer: Probe
) -> None:
    """A mesh exactly at a cap loads; one below it is refused, naming both."""
    mesh = writer(tmp_path)
    monkeypatch.setattr(mesh_files.limits, cap, value)
    mesh_files.check_mesh_file(mesh)
    monkeypatch.setattr(mesh_files.limits, cap, value - 1)
    with pytest.raises(InputError, match=rf"{value:,} \w+; the cap is {value - 1:,}"):
        mesh_files.check_mesh_file(mesh)


# --------------------------------------------------------------------------- mutations

_PROBE = """
import json, sys
from rsolc.errors import InputError
from rsolc.reflectance.materials import load_material_table
from rsolc.reflectance.satellite import load_satellite
table = load_material_table(sys.argv[1])
for path in sys.argv[2:]:
    print(json.dumps({"file": path}), flush=True)
    try:
        model = load_satellite(path, table)
        print(json.dumps({"ok": model.n_facets}), flush=True)
    except InputError as exc:
        print(json.dumps({"error": str(exc)}), flush=True)
"""


def _mutations(raw: bytes, seed: int, n: int = 24) -> list[bytes]:
    """Truncations, flipped bytes and 4-byte integers overwritten with extremes."""
    rng = np.random.default_rng(seed)
    out = [raw[:cut] for cut in sorted(rng.integers(0, len(raw), n // 3))]
    for at in rng.integers(0, len(raw), n // 3):
        out.append(raw[:at] + bytes([raw[at] ^ 0xA5]) + raw[at + 1 :])
    for at in rng.integers(0, max(len(raw) - 4, 1), n // 3):
        value = int(rng.choice([0, 2**31 - 1, 2**32 - 1, 2**16 + 3, 255]))
        out.append(raw[:at] + struct.pack("<I", value) + raw[at + 4 :])
    return out


def test_mutated_meshes_never_crash_the_loader(tmp_path: Path) -> None:
    """Seeded mutations of a valid file of each format, all through the pre-check
    and the loader in one child process: each loads or is one line; none crashes
    (a segfault of the loader would end the child: its last file is the culprit)."""
    base, buf = gltf_parts()
    put(tmp_path / "t.bin", buf)
    put(tmp_path / "t.mtl", "newmtl aluminum\n")
    sources = {
        ".ply": ply_ascii([(0, 2, 1), (0, 1, 3, 2)]).encode(),
        "b.ply": ply_binary([(0, 2, 1), (0, 1, 3), (0, 3, 2, 1)]),
        ".stl": stl_binary(),
        "a.stl": stl_ascii().encode(),
        ".glb": glb_bytes(),
        ".gltf": json.dumps(base).encode(),
        ".obj": obj_text().encode(),
    }
    paths = []
    for k, (suffix, raw) in enumerate(sources.items()):
        ext = "." + suffix.rsplit(".", 1)[1]
        for m, variant in enumerate(_mutations(raw, seed=k)):
            paths.append(put(tmp_path / f"m{k}_{m}{ext}", variant))
    res = subprocess.run(
        [sys.executable, "-c", _PROBE, str(DATA / "materials.toml"), *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env=child_env(None),
        preexec_fn=limit_memory(MEMORY),
    )
    records = [json.loads(line) for line in res.stdout.splitlines()]
    assert res.returncode == 0, (records[-1:], res.stderr[-2000:])
    assert len(records) == 2 * len(paths)
    for head, body in zip(records[::2], records[1::2], strict=True):
        if "error" in body:
            error = body["error"]
            assert len(error.splitlines()) == 1 and error.isprintable(), error
            assert error.startswith(head["file"]), error
        else:
            assert body["ok"] > 0, head


# --------------------------------------------------------------------------- valid meshes


def _tetra(model: Any) -> None:
    assert model.n_facets == 4
    assert model.areas.sum() == pytest.approx(TETRA_AREA, rel=1e-6)
    inside = np.array([0.25, 0.25, 0.25])
    assert np.all(np.sum((model.centroids - inside) * model.normals, axis=1) > 0)


VALID: dict[str, Probe] = {
    "obj + mtl": obj_pair,
    "obj crlf": lambda t: put(obj_pair(t), obj_text().replace("\n", "\r\n")),
    "obj polygons": lambda t: put(
        t / "q.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n",
    ),
    "obj slashes and negatives": lambda t: put(
        t / "s.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
        "f 1/1/1 3/1/1 2/1/1\nf -4//-1 -3//-1 -1//-1\nf 1/1 4/1 3/1\nf 2 3 4\n",
    ),
    "ply ascii": lambda t: put(t / "t.ply", ply_ascii()),
    "ply ascii quads": lambda t: put(t / "q.ply", ply_ascii([*TETRA_F[:3], (1, 2, 3, 3)])),
    "ply binary": lambda t: put(t / "t.ply", ply_binary()),
    "ply binary big endian": lambda t: put(t / "t.ply", ply_binary(endian=">")),
    "ply binary mixed": lambda t: put(
        t / "m.ply", ply_binary([(0, 2, 1), (0, 1, 3, 3), (0, 3, 2), (1, 2, 3)])
    ),
    "stl ascii": lambda t: put(t / "t.stl", stl_ascii()),
    "stl binary": lambda t: put(t / "t.stl", stl_binary()),
    "gltf + bin": gltf_pair,
    "gltf data uri": lambda t: put(
        t / "d.gltf",
        json.dumps(
            gltf_parts(
                "data:application/octet-stream;base64," + base64.b64encode(gltf_parts()[1]).decode()
            )[0]
        ),
    ),
    "glb": lambda t: put(t / "t.glb", glb_bytes()),
}


@pytest.mark.parametrize("name", sorted(VALID))
def test_valid_meshes_still_load(tmp_path: Path, table: MaterialTable, name: str) -> None:
    mesh = VALID[name](tmp_path)
    model = load_satellite(mesh, table, default_material="aluminum")
    if name == "obj polygons":
        assert model.n_facets == 12 and model.areas.sum() == pytest.approx(6.0)
    else:
        _tetra(model)
    raw = _core.load_mesh(str(mesh), list(table.names), 1.0, "aluminum", dict(table.aliases))
    np.testing.assert_array_equal(model.corners, raw["corners"])


def test_gltf_instances_and_unopened_images_load(tmp_path: Path, table: MaterialTable) -> None:
    doc, _ = gltf_parts()
    doc["nodes"] = [{"children": [1, 1, 1]}, {"mesh": 0}]
    doc["images"] = [{"uri": "textures/absent.png"}]
    model = load_satellite(gltf_pair(tmp_path, doc), table)
    assert model.n_facets == 12  # the loader builds a node named three times three times
    summary = mesh_files.check_mesh_file(tmp_path / "t.gltf")
    assert (summary.faces, summary.nodes) == (12, 4)
    assert summary.side_files == [tmp_path / "t.bin"]


SHIPPED = [
    *sorted((DATA / "meshes").glob("*.obj")),
    *sorted(p for p in TEST_DATA.glob("*.obj") if p.name != "unknown_material.obj"),
]


@pytest.mark.parametrize("mesh", SHIPPED, ids=lambda p: p.name)
def test_shipped_meshes_load_with_the_loaders_facets(mesh: Path, tmp_path: Path) -> None:
    table = _table() if mesh.parent == DATA / "meshes" else _paint_metal(tmp_path)
    model = load_satellite(mesh, table)
    default = table.default_material or ""
    raw = _core.load_mesh(str(mesh), list(table.names), 1.0, default, dict(table.aliases))
    for key in ("normals", "areas", "centroids", "material_index", "corners"):
        np.testing.assert_array_equal(getattr(model, key), raw[key], err_msg=key)
    summary = mesh_files.check_mesh_file(mesh)
    assert summary.faces >= model.n_facets + model.dropped_faces


def _paint_metal(tmp_path: Path) -> MaterialTable:
    params = (
        "n = 1.5\nk = 0\nsigma = 0.1\npsi = 0.1\nomega = 0.1\nB = 0.1\nrho_d = 0.1\nrho_v = 0\n"
    )
    path = put(tmp_path / "m.toml", f"[materials.paint]\n{params}[materials.metal]\n{params}")
    return load_material_table(path)
