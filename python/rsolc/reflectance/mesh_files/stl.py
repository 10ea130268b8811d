"""STL: binary (84 + 50 n bytes exactly) or ASCII, facets counted."""

from __future__ import annotations

import re

from rsolc.reading import LIMITS, read_bytes
from rsolc.reflectance.mesh_files.common import (
    Tally,
    read_at,
)

# ------------------------------------------------------------------ STL


def check_stl(tally: Tally, scale: float) -> None:
    """Binary when 84 + 50 n bytes (n the declared facets), else ASCII text
    starting with ``solid`` (the loader's own test, in that order)."""
    mesh, size = tally.mesh, tally.summary.bytes_read
    head = read_at(mesh, 0, 84)
    declared = int.from_bytes(head[80:84], "little") if size >= 84 else None
    if declared is not None and 84 + 50 * declared == size:
        if declared == 0:
            raise tally.error("a binary STL with no facets")
        tally.faces(declared)
        tally.vertices(3 * declared)
        tally.parts(1, "solids")
        return
    data = read_bytes(mesh, LIMITS["mesh"], what="mesh")
    start = re.match(rb"[ \t\r\n\f\v]*", data)
    body = start.end() if start else 0
    if not data.startswith(b"solid", body) or len(data) <= body + 5:
        sized = "" if declared is None else f" (binary: 84 + 50 x {declared:,} facets)"
        raise tally.error(
            f"not an STL file: {size:,} bytes is not the size its header declares{sized}, "
            "and it is not text starting with 'solid'"
        )
    if size >= 500 and max(data[body : body + 500]) > 127:
        raise tally.error("not an ASCII STL: a byte above 127 in its first 500 bytes")
    # Upper bounds, from the loader's own tokens ("facet" opens a face and
    # reserves 3 normals, "vertex" adds one corner, "solid" starts a mesh).
    facets = data.count(b"facet") - data.count(b"endfacet")
    corners = data.count(b"vertex")
    tally.faces(max(facets, corners // 3))
    tally.vertices(max(3 * facets, corners))
    tally.parts(data.count(b"solid") - data.count(b"endsolid"), "solids")
