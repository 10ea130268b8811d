"""The caps on what a mesh makes the loader build, and the sizes it may read
(docs/formats.md, "Meshes: what is read and the limits")."""

from __future__ import annotations

import stat

KIB = 1 << 10
MIB = 1 << 20

#: Faces the loader may make (triangles once polygons are split; points and
#: lines count too; glTF nodes that instance a mesh count it each time). The
#: engine keeps ~330 bytes per facet (assimp's scene + rsolc's arrays): a
#: mesh at the caps peaks at 0.6-0.9 GiB in ``mesh-info`` (bench_mesh_readers).
MAX_FACES = 2_000_000
#: Vertex records: OBJ ``v``/``vt``/``vn`` lines, PLY vertices, glTF
#: POSITION counts (times 1 + morph targets), binary STL 3 per facet.
MAX_VERTICES = 6_000_000
#: Parts the loader makes a mesh or node of: OBJ ``o``, ``g``, ``usemtl``
#: and ``mtllib`` lines, ASCII STL solids, glTF primitives (~7 KB each).
MAX_PARTS = 10_000
#: Materials (an OBJ material costs ~33 KB in the loader).
MAX_MATERIALS = 1_000
#: glTF node instances (and skin bones) the loader makes (~1 KB each).
MAX_NODES = 100_000
#: Deepest glTF node hierarchy (the loader recurses once per level).
MAX_NODE_DEPTH = 64
#: glTF accessor data the loader decodes (4 bytes a component), every
#: reference to an accessor counted.
MAX_DECODED_BYTES = 256 * MIB
#: Largest glTF JSON (a ``.gltf`` file, a GLB's JSON chunk).
GLTF_JSON_LIMIT = 64 * MIB
#: Most JSON tokens (``{ [ , :``) in a glTF JSON, bounding its parsed size.
MAX_JSON_TOKENS = 4_000_000
#: Longest line of an OBJ, MTL or ASCII PLY.
MAX_LINE_BYTES = 1 * MIB
#: A PLY header must end within this many bytes.
PLY_HEADER_LIMIT = 64 * KIB
#: Values of PLY elements other than vertex and face (edges, materials: the
#: loader keeps each as an object of its own).
MAX_PLY_OTHER_VALUES = 1_000_000
#: Largest vertex coordinate accepted, metres (after the scale): far beyond
#: any spacecraft, small enough that areas and normals stay finite.
MAX_EXTENT_M = 1e4

#: The formats read, by suffix.
SUFFIXES = (".obj", ".stl", ".ply", ".gltf", ".glb")

CHUNK = 1 * MIB  # text is scanned in chunks of about this many bytes

KINDS = {
    stat.S_IFDIR: "a directory",
    stat.S_IFIFO: "a FIFO (named pipe)",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}
