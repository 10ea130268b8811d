#!/usr/bin/env python3
"""Build the shipped RANGE-A-like 1.5U CubeSat mesh for rsolc.

Writes data/meshes/range_a_1p5u.obj and data/meshes/range_a_1p5u.mtl.

The mesh is a *model* built from the description of RANGE-A in Badura,
Valenta & Gunter (Fig. 1b and Sect. 5): a 1.5U CubeSat body
(10 x 10 x 17 cm) with silicon solar cells on the four long faces,
aluminium rails, margins and end plates, and a white-painted GPS patch.
It is not RANGE-A's CAD model; the sizes of the rails (8.5 mm, the CubeSat
standard rail width), the end margins and the GPS patch are modelling
choices, documented in data/README.md.

Layout (body frame, metres, box centred at the origin):

* x, y in [-0.05, 0.05], z in [-0.085, 0.085].
* Long faces (+x, -x, +y, -y; 0.10 x 0.17 m each): an aluminium rail strip
  8.5 mm wide along each long edge, aluminium end margins 10 mm high at
  both ends, and between them the solar-cell area (83 x 150 mm).
* End plates (+z, -z): aluminium; the +z plate carries a 50 x 50 mm
  white-paint GPS patch at its centre (modelled, not measured).

Every face is tiled by a tensor grid of rectangles whose grid lines include
the region borders, and every rectangle is split into two triangles. The
grids of neighbouring faces share their vertices along the common edges,
so the mesh is closed and edge-manifold (checked below). For that the
lines of the patch borders (+-25 mm) run on round the long faces and across
the -z plate, which splits each face's cell area into three columns
(16.5, 50, 16.5 mm wide) and gives 220 triangles:
4 long faces x 5 x 3 cells + 2 end plates x 5 x 5 cells, x 2.
All triangles wind counter-clockwise seen from outside (right-hand-rule
normal points out of the box).

Coordinates are built on an integer grid of 0.1 mm so the output is exact
and deterministic. Standard library only.

Usage:
    python3 scripts/build_cubesat.py            # write the files, print a summary
    python3 scripts/build_cubesat.py --check    # verify the files on disk are current
    python3 scripts/build_cubesat.py --out-dir DIR
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "range_a_1p5u"
SCRIPT = "scripts/build_cubesat.py"

# Geometry in integer units of 0.1 mm (1 unit = 1e-4 m).
UNIT_M = 1e-4
HALF_W = 500  # half the 0.10 m side (x, y)
HALF_L = 850  # half the 0.17 m length (z)
RAIL = 85  # 8.5 mm rail strip along each long edge (CubeSat standard rail width)
MARGIN = 100  # 10 mm aluminium margin at each end of the long faces
CELL_ROWS = 1  # rows of cell rectangles along z in the 83 x 150 mm cell area
PATCH_HALF = 250  # the GPS patch is 50 x 50 mm, centred on the +z plate

SOLAR = "solar_panel"
ALUMINUM = "aluminum"
WHITE = "white_paint"
MATERIAL_ORDER = (SOLAR, ALUMINUM, WHITE)

# Display colours for the .mtl (viewers only: rsolc's radiometry uses the
# Beard-Maxwell parameters in data/materials.toml, not these).
MTL = {
    SOLAR: {
        "comment": "silicon solar cells under cover glass (dark blue)",
        "Kd": (0.05, 0.08, 0.22),
        "Ks": (0.30, 0.30, 0.35),
        "Ns": 200.0,
    },
    ALUMINUM: {
        "comment": "aluminium 6061 structure: rails, margins, end plates (light grey)",
        "Kd": (0.77, 0.78, 0.80),
        "Ks": (0.50, 0.50, 0.50),
        "Ns": 60.0,
    },
    WHITE: {
        "comment": "white paint on the GPS patch (off-white)",
        "Kd": (0.90, 0.90, 0.88),
        "Ks": (0.20, 0.20, 0.20),
        "Ns": 30.0,
    },
}


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _long_face_material(u_lo, u_hi, v_lo, v_hi):
    """Material of a grid cell on a long face (u across, v = z along)."""
    in_cells_u = u_lo >= -HALF_W + RAIL and u_hi <= HALF_W - RAIL
    in_cells_v = v_lo >= -HALF_L + MARGIN and v_hi <= HALF_L - MARGIN
    return SOLAR if (in_cells_u and in_cells_v) else ALUMINUM


def _end_plate_material(has_patch):
    def material(u_lo, u_hi, v_lo, v_hi):
        if (
            has_patch
            and u_lo >= -PATCH_HALF
            and u_hi <= PATCH_HALF
            and v_lo >= -PATCH_HALF
            and v_hi <= PATCH_HALF
        ):
            return WHITE
        return ALUMINUM

    return material


def faces():
    """The six box faces: (label, outward normal, origin, u axis, v axis,
    u breaks, v breaks, material function). Points are origin + u*eu + v*ev,
    with eu x ev = outward normal, all in 0.1 mm units."""
    # One set of grid lines across the faces, shared by the long faces (u)
    # and both end plates (u and v): the rail lines and the GPS patch
    # borders. For the mesh to be closed without T-junctions, the patch
    # border lines have to run on round the long faces and across the -z
    # plate too (a rectangle tiling cannot stop them at the plate's edge).
    across = [-HALF_W, -HALF_W + RAIL, -PATCH_HALF, PATCH_HALF, HALF_W - RAIL, HALF_W]
    cell_lo, cell_hi = -HALF_L + MARGIN, HALF_L - MARGIN
    if (cell_hi - cell_lo) % CELL_ROWS:
        raise ValueError("cell area does not split evenly on the 0.1 mm grid")
    step = (cell_hi - cell_lo) // CELL_ROWS
    v_long = [-HALF_L] + [cell_lo + i * step for i in range(CELL_ROWS + 1)] + [HALF_L]
    ez = (0, 0, 1)
    out = []
    for label, n in (("+x", (1, 0, 0)), ("+y", (0, 1, 0)), ("-x", (-1, 0, 0)), ("-y", (0, -1, 0))):
        eu = _cross(ez, n)  # eu x ez = n
        origin = (n[0] * HALF_W, n[1] * HALF_W, 0)
        out.append((label, n, origin, eu, ez, across, v_long, _long_face_material))
    out.append(
        (
            "+z",
            (0, 0, 1),
            (0, 0, HALF_L),
            (1, 0, 0),
            (0, 1, 0),
            across,
            across,
            _end_plate_material(True),
        )
    )
    out.append(
        (
            "-z",
            (0, 0, -1),
            (0, 0, -HALF_L),
            (0, 1, 0),
            (1, 0, 0),
            across,
            across,
            _end_plate_material(False),
        )
    )
    return out


def build():
    """Return (vertices, triangles): integer vertex tuples and
    (i0, i1, i2, material, face label) with 0-based indices."""
    index = {}
    vertices = []

    def vid(p):
        if p not in index:
            index[p] = len(vertices)
            vertices.append(p)
        return index[p]

    tris = []
    for label, _n, o, eu, ev, ub, vb, material in faces():
        for j in range(len(vb) - 1):
            for i in range(len(ub) - 1):
                mat = material(ub[i], ub[i + 1], vb[j], vb[j + 1])

                def pt(u, v, o=o, eu=eu, ev=ev):
                    return tuple(o[k] + u * eu[k] + v * ev[k] for k in range(3))

                p00 = vid(pt(ub[i], vb[j]))
                p10 = vid(pt(ub[i + 1], vb[j]))
                p11 = vid(pt(ub[i + 1], vb[j + 1]))
                p01 = vid(pt(ub[i], vb[j + 1]))
                tris.append((p00, p10, p11, mat, label))
                tris.append((p00, p11, p01, mat, label))
    return vertices, tris


def _require(ok, message):
    if not ok:
        raise RuntimeError(f"mesh check failed: {message}")


def check(vertices, tris):
    """Assert the mesh is a closed, outward-wound, edge-manifold box."""
    directed = {}
    for a, b, c, _m, _l in tris:
        pa, pb, pc = vertices[a], vertices[b], vertices[c]
        nrm = _cross(_sub(pb, pa), _sub(pc, pa))
        _require(nrm != (0, 0, 0), "zero-area triangle")
        centroid3 = tuple(pa[k] + pb[k] + pc[k] for k in range(3))
        _require(_dot(nrm, centroid3) > 0, "inward-wound triangle")  # convex, origin inside
        for e in ((a, b), (b, c), (c, a)):
            _require(e not in directed, "edge used twice in the same direction")
            directed[e] = True
    for a, b in directed:
        _require((b, a) in directed, "open edge (mesh not closed / T-junction)")
    n_edges = len(directed) // 2
    euler = len(vertices) - n_edges + len(tris)
    _require(euler == 2, f"Euler characteristic {euler} != 2")
    # Closed surface: the area vectors sum to zero (exactly, on the integer grid).
    total = [0, 0, 0]
    for a, b, c, _m, _l in tris:
        nrm = _cross(_sub(vertices[b], vertices[a]), _sub(vertices[c], vertices[a]))
        for k in range(3):
            total[k] += nrm[k]
    _require(total == [0, 0, 0], "area vectors do not sum to zero")


def areas(vertices, tris):
    """Facet count and area (m^2) per material, from the integer grid."""
    out = {m: [0, 0] for m in MATERIAL_ORDER}  # [count, 2*area in units^2]
    for a, b, c, m, _l in tris:
        nrm = _cross(_sub(vertices[b], vertices[a]), _sub(vertices[c], vertices[a]))
        # Every facet is axis-aligned, so |n| is the one non-zero component.
        out[m][0] += 1
        out[m][1] += abs(nrm[0]) + abs(nrm[1]) + abs(nrm[2])
    return {m: (cnt, twice * UNIT_M * UNIT_M / 2) for m, (cnt, twice) in out.items()}


def _fmt(x_units):
    """Exact decimal metres for an integer number of 0.1 mm units."""
    s = f"{x_units * UNIT_M:.4f}"
    return "0.0000" if s == "-0.0000" else s


def render(vertices, tris):
    stats = areas(vertices, tris)
    total_area = sum(a for _c, a in stats.values())
    lines = [
        f"# {NAME}.obj -- generated by {SCRIPT}; do not edit by hand, rerun the script.",
        "# 1.5U CubeSat modelled on RANGE-A (Badura, Valenta & Gunter, Fig. 1b).",
        "# A MODEL built from the paper's description, not RANGE-A's real CAD.",
        "# Units: metres. Body frame: box centred at the origin,",
        "#   x, y in [-0.05, 0.05], z in [-0.085, 0.085] (10 x 10 x 17 cm).",
        "# Long faces (+-x, +-y): aluminium rail strips 8.5 mm wide along each long edge,",
        "#   aluminium end margins 10 mm, solar cells 83 x 150 mm in between.",
        "# End plates (+-z): aluminium. +z carries a 50 x 50 mm white-paint GPS patch",
        "#   at its centre; the patch size and position are MODELLED, NOT MEASURED.",
        "# Each face is a flat grid of rectangles (lines at the region borders, shared",
        "#   with the neighbouring faces), each split in 2 triangles. Closed, edge-manifold;",
        "#   triangles wind counter-clockwise seen from outside (right-hand normal points out).",
        f"# {len(vertices)} vertices, {len(tris)} triangles, total area {total_area:.6f} m^2:",
    ]
    for m in MATERIAL_ORDER:
        cnt, a = stats[m]
        lines.append(f"#   {m:<12s} {cnt:4d} triangles  {a:.6f} m^2")
    lines.append(f"mtllib {NAME}.mtl")
    for p in vertices:
        lines.append("v " + " ".join(_fmt(c) for c in p))
    for m in MATERIAL_ORDER:
        group = [t for t in tris if t[3] == m]
        if not group:
            continue
        lines.append(f"usemtl {m}")
        for a, b, c, _m, _l in group:
            lines.append(f"f {a + 1} {b + 1} {c + 1}")
    obj = "\n".join(lines) + "\n"

    mtl_lines = [
        f"# {NAME}.mtl -- generated by {SCRIPT}; do not edit by hand, rerun the script.",
        "# Display colours only. rsolc's radiometry uses the Beard-Maxwell",
        "# parameters of the same material names in data/materials.toml.",
    ]
    for m in MATERIAL_ORDER:
        d = MTL[m]
        mtl_lines += [
            "",
            f"# {d['comment']}",
            f"newmtl {m}",
            "Ka 0.000 0.000 0.000",
            "Kd " + " ".join(f"{c:.3f}" for c in d["Kd"]),
            "Ks " + " ".join(f"{c:.3f}" for c in d["Ks"]),
            f"Ns {d['Ns']:.1f}",
            "d 1.0",
            "illum 2",
        ]
    mtl = "\n".join(mtl_lines) + "\n"
    return obj, mtl, stats, total_area


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default_out = Path(__file__).resolve().parent.parent / "data" / "meshes"
    ap.add_argument(
        "--out-dir", type=Path, default=default_out, help=f"output folder (default: {default_out})"
    )
    ap.add_argument(
        "--check",
        action="store_true",
        help="do not write; exit 1 if the files on disk differ from what the script makes",
    )
    args = ap.parse_args(argv)

    vertices, tris = build()
    check(vertices, tris)
    obj, mtl, stats, total_area = render(vertices, tris)
    targets = {args.out_dir / f"{NAME}.obj": obj, args.out_dir / f"{NAME}.mtl": mtl}

    if args.check:
        stale = [
            p
            for p, text in targets.items()
            if not p.is_file() or p.read_text(encoding="utf-8") != text
        ]
        for p in stale:
            print(f"out of date: {p}", file=sys.stderr)
        return 1 if stale else 0

    args.out_dir.mkdir(parents=True, exist_ok=True)
    for p, text in targets.items():
        with open(p, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        print(f"wrote {p}")
    print(f"{len(vertices)} vertices, {len(tris)} triangles (facets)")
    for m in MATERIAL_ORDER:
        cnt, a = stats[m]
        print(f"  {m:<12s} {cnt:4d} facets  {a:.6f} m^2")
    print(f"  {'total':<12s} {len(tris):4d} facets  {total_area:.6f} m^2")
    return 0


if __name__ == "__main__":
    sys.exit(main())
