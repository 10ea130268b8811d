"""Peak memory and time of ``rsolc mesh-info`` on the worst meshes each reader
accepts (at the caps of rsolc.reflectance.mesh_files) and on hostile ones it
refuses (issue 24: declared sizes, side files, degenerate faces).

Every case is written to a temporary folder, then ``rsolc mesh-info MESH``
runs in a child process; its peak resident set size comes from the child's
own ``rusage`` (through a small launcher), its time from the wall clock. The
child runs under an address-space limit (``--limit-gib``, 6 by default) so that a
regression cannot take the machine down (a case that hits it exits 70 or
dies). Two reference rows (a 1e5- and a 1e6-face OBJ grid) give the
engine's cost per facet.

Usage: .venv/bin/python benchmarks/bench_mesh_readers.py [--only NAME ...]
       [--limit-gib 6] [--timeout 600] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rsolc.reflectance import mesh_files as mf
from timing import machine

REPO = Path(__file__).resolve().parents[1]
GIB = 1 << 30


# ---------------------------------------------------------------- writers


def _lines(path: Path, rows: list[bytes]) -> None:
    with path.open("wb") as f:
        f.writelines(rows)


def _format(fmt: str, values: np.ndarray, chunk: int = 200_000) -> list[bytes]:
    """``fmt % row`` for each row of ``values`` (as bytes, with line ends)."""
    out: list[bytes] = []
    for start in range(0, len(values), chunk):
        block = values[start : start + chunk]
        out.append(("\n".join(fmt % tuple(row) for row in block.tolist()) + "\n").encode())
    return out


def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A wavy square of 2 n^2 triangles: vertices (float) and faces (0-based)."""
    xs = np.linspace(0.0, 1.0, n + 1)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), 0.01 * np.sin(7 * x.ravel())], axis=1)
    i = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = i[:-1, :-1].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel(), i[:-1, 1:].ravel()
    return v, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def obj_grid(n: int) -> Callable[[Path], Path]:
    def write(folder: Path) -> Path:
        v, f = _grid(n)
        path = folder / "grid.obj"
        _lines(path, _format("v %.6f %.6f %.6f", v) + _format("f %d %d %d", f + 1))
        return path

    return write


def obj_worst(folder: Path) -> Path:
    """At every OBJ cap: MAX_FACES triangles with position/texture/normal per
    corner, 3e6 vertex records, MAX_PARTS parts, MAX_MATERIALS materials."""
    rng = np.random.default_rng(24)
    n_v = 1_000_000
    lib = folder / "worst.mtl"
    names = ["aluminum", *(f"m{k}" for k in range(mf.MAX_MATERIALS - 1))]
    lib.write_text("".join(f"newmtl {m}\nKd 0.5 0.5 0.5\n" for m in names), encoding="ascii")
    rows = [b"mtllib worst.mtl\nusemtl aluminum\n"]
    rows += _format("v %.5f %.5f %.5f", rng.random((n_v, 3)))
    rows += _format("vt %.5f %.5f", rng.random((n_v, 2)))
    rows += _format("vn %.4f %.4f %.4f", rng.random((n_v, 3)))
    corners = rng.integers(1, n_v + 1, size=(mf.MAX_FACES, 3))
    faces = np.repeat(corners, 3, axis=1)
    parts = mf.MAX_PARTS - 2  # mtllib and usemtl are parts too
    per = -(-mf.MAX_FACES // parts)
    for k in range(parts):
        rows.append(f"o part{k}\n".encode())
        rows += _format("f %d/%d/%d %d/%d/%d %d/%d/%d", faces[k * per : (k + 1) * per])
    path = folder / "worst.obj"
    _lines(path, rows)
    return path


def obj_degenerate(folder: Path) -> Path:
    """The hostile 100 MB OBJ: 12.5 million faces on 3 vertices."""
    path = folder / "degenerate.obj"
    with path.open("wb") as f:
        f.write(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n")
        block = b"f 1 2 3\n" * 125_000
        for _ in range(100):
            f.write(block)
    return path


def obj_zeros(folder: Path) -> Path:
    """One face word of 900,000 leading zeros: the loader's atoi steps make
    each zero a corner (900,000 triangles from a 1 MB line)."""
    path = folder / "zeros.obj"
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + b"0" * 900_000 + b"3\n")
    return path


def obj_materials(folder: Path) -> Path:
    """A 2 MB material library of 100,000 materials (~33 KB each in the loader)."""
    (folder / "many.mtl").write_bytes(b"".join(b"newmtl m%d\n" % k for k in range(100_000)))
    path = folder / "many.obj"
    path.write_bytes(b"mtllib many.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m1\nf 1 2 3\n")
    return path


def stl_binary_worst(folder: Path) -> Path:
    v, f = _grid(1000)  # 2e6 triangles
    rec = np.zeros(mf.MAX_FACES, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = v[f[: mf.MAX_FACES]].astype("<f4")
    path = folder / "worst.stl"
    path.write_bytes(b"\0" * 80 + struct.pack("<I", mf.MAX_FACES) + rec.tobytes())
    return path


def stl_ascii_worst(folder: Path) -> Path:
    """The largest ASCII STL: 1.2e6 facets (near the 256 MiB size limit)."""
    v, f = _grid(775)
    tri = v[f[:1_200_000]]
    rows = [b"solid worst\n"]
    fmt = (
        " facet normal 0 0 1\n  outer loop\n   vertex %.6f %.6f %.6f\n"
        "   vertex %.6f %.6f %.6f\n   vertex %.6f %.6f %.6f\n  endloop\n endfacet"
    )
    rows += _format(fmt, tri.reshape(len(tri), 9))
    rows.append(b"endsolid worst\n")
    path = folder / "worst_ascii.stl"
    _lines(path, rows)
    return path


def stl_declared(folder: Path) -> Path:
    """84 bytes declaring 4e9 facets."""
    path = folder / "declared.stl"
    path.write_bytes(b"\0" * 80 + struct.pack("<I", 4_000_000_000))
    return path


_PLY_VERTEX = (
    "element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
    "property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n"
    "property uchar green\nproperty uchar blue\nproperty uchar alpha\n"
    "property float s\nproperty float t\n"
)


def ply_binary_worst(folder: Path) -> Path:
    """MAX_VERTICES vertices (position, normal, colour, texture) and MAX_FACES triangles."""
    rng = np.random.default_rng(24)
    n_v, n_f = mf.MAX_VERTICES, mf.MAX_FACES
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        + _PLY_VERTEX.format(n=n_v)
        + f"element face {n_f}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    vert = np.zeros(n_v, dtype=[("p", "<f4", 3), ("n", "<f4", 3), ("c", "u1", 4), ("uv", "<f4", 2)])
    vert["p"] = rng.random((n_v, 3))
    face = np.zeros(n_f, dtype=[("k", "u1"), ("i", "<i4", 3)])
    face["k"] = 3
    face["i"] = rng.integers(0, n_v, size=(n_f, 3))
    path = folder / "worst.ply"
    with path.open("wb") as f:
        f.write(header.encode())
        f.write(vert.tobytes())
        f.write(face.tobytes())
    return path


def ply_ascii_worst(folder: Path) -> Path:
    """MAX_VERTICES and MAX_FACES as text (230 MB)."""
    rng = np.random.default_rng(24)
    n_v, n_f = mf.MAX_VERTICES, mf.MAX_FACES
    header = (
        f"ply\nformat ascii 1.0\nelement vertex {n_v}\nproperty float x\nproperty float y\n"
        f"property float z\nelement face {n_f}\nproperty list uchar int vertex_indices\n"
        "end_header\n"
    )
    rows = [header.encode()]
    rows += _format("%.5f %.5f %.5f", rng.random((n_v, 3)))
    rows += _format("3 %d %d %d", rng.integers(0, n_v, size=(n_f, 3)))
    path = folder / "worst_ascii.ply"
    _lines(path, rows)
    return path


def ply_declared(folder: Path) -> Path:
    """A PLY header declaring 1e12 vertices, and nothing after it."""
    path = folder / "declared.ply"
    path.write_text(
        "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n",
        encoding="ascii",
    )
    return path


def ply_list_bomb(folder: Path) -> Path:
    """An ASCII face whose list declares 4e9 entries (the loader resizes first)."""
    path = folder / "list.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n",
        encoding="ascii",
    )
    return path


def _gltf(n_v: int, faces: np.ndarray, bin_name: str | None) -> tuple[dict[str, Any], bytes]:
    """A glTF 2.0 document of one mesh (POSITION, NORMAL = POSITION, TEXCOORD_0)
    and its buffer."""
    rng = np.random.default_rng(24)
    pos = rng.random((n_v, 3)).astype("<f4").tobytes()
    uv = rng.random((n_v, 2)).astype("<f4").tobytes()
    idx = faces.astype("<u4").tobytes()
    buf = pos + uv + idx
    views = [(0, len(pos)), (len(pos), len(uv)), (len(pos) + len(uv), len(idx))]
    buffer: dict[str, Any] = {"byteLength": len(buf)}
    if bin_name:
        buffer["uri"] = bin_name
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [
            {
                "primitives": [
                    {"attributes": {"POSITION": 0, "NORMAL": 0, "TEXCOORD_0": 1}, "indices": 2}
                ]
            }
        ],
        "buffers": [buffer],
        "bufferViews": [{"buffer": 0, "byteOffset": o, "byteLength": n} for o, n in views],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n_v, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5126, "count": n_v, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5125, "count": faces.size, "type": "SCALAR"},
        ],
    }
    return doc, buf


def _gltf_worst_parts() -> tuple[dict[str, Any], bytes]:
    rng = np.random.default_rng(25)
    n_v = mf.MAX_VERTICES
    return _gltf(n_v, rng.integers(0, n_v, size=(mf.MAX_FACES, 3)), None)


def gltf_worst(folder: Path) -> Path:
    """MAX_VERTICES, MAX_FACES, 216 MB decoded (NORMAL reuses POSITION's accessor)."""
    doc, buf = _gltf_worst_parts()
    doc["buffers"][0]["uri"] = "worst.bin"
    (folder / "worst.bin").write_bytes(buf)
    path = folder / "worst.gltf"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _glb(doc: dict[str, Any], body: bytes) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body += b"\0" * (-len(body) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    chunks += struct.pack("<II", len(body), 0x004E4942) + body
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def glb_worst(folder: Path) -> Path:
    doc, buf = _gltf_worst_parts()
    path = folder / "worst.glb"
    path.write_bytes(_glb(doc, buf))
    return path


def glb_22_bytes(folder: Path) -> Path:
    """The hostile 22-byte GLB whose JSON chunk declares 4 GB."""
    path = folder / "bomb.glb"
    path.write_bytes(b"glTF" + struct.pack("<IIII", 2, 22, 0xFFFFFFF0, 0x4E4F534A) + b"{}")
    return path


def gltf_fifo(folder: Path) -> Path:
    """A buffer URI naming a FIFO (hung the loader forever)."""
    doc, _ = _gltf(3, np.array([[0, 1, 2]]), "pipe.bin")
    os.mkfifo(folder / "pipe.bin")
    path = folder / "fifo.gltf"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def gltf_big_file(folder: Path) -> Path:
    """A buffer URI naming a 4 GB (sparse) file, byteLength all of it."""
    doc, buf = _gltf(3, np.array([[0, 1, 2]]), "big.bin")
    with (folder / "big.bin").open("wb") as f:
        f.write(buf)
        f.truncate(4 * GIB - 4)
    doc["buffers"][0]["byteLength"] = 4 * GIB - 4
    path = folder / "big.gltf"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def gltf_instances(folder: Path) -> Path:
    """A 20-level binary DAG of nodes: 2^20 instances of one triangle."""
    doc, buf = _gltf(3, np.array([[0, 1, 2]]), "tri.bin")
    (folder / "tri.bin").write_bytes(buf)
    doc["nodes"] = [{"children": [k + 1, k + 1]} for k in range(20)] + [{"mesh": 0}]
    path = folder / "dag.gltf"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def gltf_accessor(folder: Path) -> Path:
    """An accessor declaring 1e9 vertices over a 36-byte view."""
    doc, buf = _gltf(3, np.array([[0, 1, 2]]), "tri.bin")
    (folder / "tri.bin").write_bytes(buf)
    doc["accessors"][0]["count"] = 1_000_000_000
    path = folder / "count.gltf"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


@dataclass(frozen=True)
class Case:
    name: str
    kind: str  # "reference", "accepted" (at the caps) or "refused" (hostile)
    write: Callable[[Path], Path]


CASES = (
    Case("obj grid 1e5 faces", "reference", obj_grid(224)),
    Case("obj grid 1e6 faces", "reference", obj_grid(708)),
    Case("obj at the caps", "accepted", obj_worst),
    Case("stl binary 2e6 facets", "accepted", stl_binary_worst),
    Case("stl ascii 1.2e6 facets", "accepted", stl_ascii_worst),
    Case("ply binary at the caps", "accepted", ply_binary_worst),
    Case("ply ascii at the caps", "accepted", ply_ascii_worst),
    Case("gltf + .bin at the caps", "accepted", gltf_worst),
    Case("glb at the caps", "accepted", glb_worst),
    Case("glb 22 bytes, 4 GB chunk", "refused", glb_22_bytes),
    Case("gltf buffer uri a FIFO", "refused", gltf_fifo),
    Case("gltf buffer uri 4 GB file", "refused", gltf_big_file),
    Case("gltf 2^20 node instances", "refused", gltf_instances),
    Case("gltf accessor count 1e9", "refused", gltf_accessor),
    Case("obj 100 MB degenerate", "refused", obj_degenerate),
    Case("obj 900k leading zeros", "refused", obj_zeros),
    Case("obj mtl 100k materials", "refused", obj_materials),
    Case("stl declaring 4e9 facets", "refused", stl_declared),
    Case("ply declaring 1e12 vertices", "refused", ply_declared),
    Case("ply list of 4e9 entries", "refused", ply_list_bomb),
)


# ---------------------------------------------------------------- running


#: Runs the command (argv[4:]) under an address-space limit and prints its exit
#: status, peak RSS (KiB) and seconds. A small launcher forks the command, so
#: the command's ru_maxrss is its own (a child's counts its parent's pages at
#: the fork, and this script grows while it writes the cases).
LAUNCHER = """
import resource, subprocess, sys, time
limit, timeout, out = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
def cap():
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
with open(out, "wb") as f:
    t0 = time.perf_counter()
    try:
        code = subprocess.run(sys.argv[4:], stdout=f, stderr=f, preexec_fn=cap,
                              timeout=timeout).returncode
    except subprocess.TimeoutExpired:
        code = -9
    seconds = time.perf_counter() - t0
print(code, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, seconds)
"""


def run_case(case: Case, limit: int, timeout: float) -> dict[str, Any]:
    """Write the case, run ``rsolc mesh-info`` on it in a child; its peak RSS and time."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO / "python"), str(REPO / "cli"), env.get("PYTHONPATH", "")]
    )
    with tempfile.TemporaryDirectory(prefix="rsolc-mesh-bench-") as tmp:
        path = case.write(Path(tmp))
        size = sum(p.stat().st_size for p in Path(tmp).iterdir() if p.is_file())
        log = Path(tmp, "output.txt")
        cmd = [sys.executable, "-m", "rsolc_cli.main", "mesh-info", str(path)]
        launch = [sys.executable, "-c", LAUNCHER, str(limit), str(timeout), str(log), *cmd]
        done = subprocess.run(launch, capture_output=True, text=True, env=env, check=True)
        code, rss, seconds = done.stdout.split()
        lines = log.read_text(errors="replace").strip().splitlines()
    return {
        "case": case.name,
        "kind": case.kind,
        "files_mib": size / 2**20,
        "exit": int(code),
        "peak_rss_mib": int(rss) / 1024,
        "seconds": float(seconds),
        "says": lines[0][:200] if lines else "",
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="case names containing these words")
    ap.add_argument("--limit-gib", type=float, default=6.0, help="address-space limit, GiB")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per case")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cases = [c for c in CASES if not args.only or any(w in c.name for w in args.only)]
    rows = [run_case(c, int(args.limit_gib * GIB), args.timeout) for c in cases]
    caps = {
        "MAX_FACES": mf.MAX_FACES,
        "MAX_VERTICES": mf.MAX_VERTICES,
        "MAX_PARTS": mf.MAX_PARTS,
        "MAX_MATERIALS": mf.MAX_MATERIALS,
        "MAX_NODES": mf.MAX_NODES,
        "MAX_DECODED_BYTES": mf.MAX_DECODED_BYTES,
    }
    if args.json:
        print(json.dumps({"machine": machine(), "caps": caps, "rows": rows}, indent=2))
        return
    print(f"rsolc mesh-info, one child per case; {machine()}")
    print("caps: " + ", ".join(f"{k} {v:,}" for k, v in caps.items()))
    print(f"{'case':<30}{'kind':<10}{'files':>10}{'exit':>6}{'peak RSS':>11}{'time':>9}")
    for r in rows:
        print(
            f"{r['case']:<30}{r['kind']:<10}{r['files_mib']:>7.1f} MiB{r['exit']:>6}"
            f"{r['peak_rss_mib']:>7.0f} MiB{r['seconds']:>8.2f}s"
        )
    print()
    for r in rows:
        print(f"{r['case']}: {r['says']}")


if __name__ == "__main__":
    main()
