"""glTF and GLB: chunks, buffers, views and accessors against the bytes that
hold them, node instances and decoded data capped."""

from __future__ import annotations

import re
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rsolc.errors import InputError
from rsolc.reading import decode_text, parse_json, read_bytes
from rsolc.reflectance.mesh_files import limits
from rsolc.reflectance.mesh_files.common import (
    Tally,
    fmt_size,
    maybe_side_file,
    read_at,
    side_file,
)

# ------------------------------------------------------------------ glTF / GLB

_GLB_JSON = 0x4E4F534A
_GLB_BIN = 0x004E4942
_COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_ATTRIBUTE_PREFIXES = ("POSITION", "NORMAL", "TANGENT", "TEXCOORD", "COLOR", "JOINTS", "WEIGHTS")
_ATTRIBUTE = re.compile(r"POSITION|NORMAL|TANGENT|(?:TEXCOORD|COLOR|JOINTS|WEIGHTS)_[0-7]")
_BASE64 = re.compile(r"[A-Za-z0-9+/]*={0,2}")
_DRACO = "KHR_draco_mesh_compression"


def _mode_faces(mode: int, n: int) -> int:
    """Faces the loader makes of n indices in primitive ``mode``."""
    return {
        0: n,
        1: n // 2,
        2: n,
        3: max(n - 1, 0),
        4: n // 3,
        5: max(n - 2, 0),
        6: max(n - 2, 0),
    }[mode]


@dataclass
class _View:
    buffer: int
    offset: int
    length: int
    stride: int | None


def check_gltf(tally: Tally, scale: float) -> None:
    size = tally.summary.bytes_read
    if size > limits.GLTF_JSON_LIMIT:
        raise tally.error(
            f"glTF JSON too large: {fmt_size(size)} "
            f"(the limit is {fmt_size(limits.GLTF_JSON_LIMIT)}; "
            "keep the buffers in .bin files)"
        )
    raw = read_bytes(tally.mesh, limits.GLTF_JSON_LIMIT, what="mesh")
    _Gltf(_gltf_json(raw, tally), tally, body=None).check()


def check_glb(tally: Tally, scale: float) -> None:
    """The 12-byte header (magic, version 2, total length = the file's size),
    the JSON chunk (first, within the file and limits.GLTF_JSON_LIMIT), an optional
    BIN chunk within the file; only the JSON is read."""
    mesh, size = tally.mesh, tally.summary.bytes_read
    head = read_at(mesh, 0, 20)
    if len(head) < 20 or head[:4] != b"glTF":
        raise tally.error("not a GLB file: it does not start with 'glTF' and a 20-byte header")
    version, length, json_length, json_type = struct.unpack_from("<IIII", head, 4)
    if version != 2:
        raise tally.error(f"GLB version {version}: rsolc reads glTF 2.0 (version 2)")
    if length != size:
        raise tally.error(f"the GLB header declares {length:,} bytes; the file has {size:,}")
    if json_type != _GLB_JSON:
        raise tally.error("the GLB's first chunk is not its JSON chunk")
    if 20 + json_length > size:
        raise tally.error(
            f"the GLB's JSON chunk declares {json_length:,} bytes; the file has {size - 20:,} "
            "after the header"
        )
    if json_length > limits.GLTF_JSON_LIMIT:
        raise tally.error(
            f"the GLB's JSON chunk is {fmt_size(json_length)} "
            f"(the limit is {fmt_size(limits.GLTF_JSON_LIMIT)})"
        )
    body = _glb_body(mesh, size, json_length, tally)
    raw = read_at(mesh, 20, json_length)
    _Gltf(_gltf_json(raw, tally), tally, body=body).check()


def _glb_body(mesh: Path, size: int, json_length: int, tally: Tally) -> int | None:
    """The BIN chunk's length (None without one), as the loader finds it."""
    at = 20 + json_length + (-json_length % 4)
    if size < at + 8:
        return None
    bin_length, bin_type = struct.unpack("<II", read_at(mesh, at, 8))
    if bin_type != _GLB_BIN:
        raise tally.error("the GLB's second chunk is not a BIN chunk")
    if at + 8 + bin_length > size:
        raise tally.error(
            f"the GLB's BIN chunk declares {bin_length:,} bytes; the file has "
            f"{size - at - 8:,} after its header"
        )
    return int(bin_length)


def _gltf_json(raw: bytes, tally: Tally) -> dict[str, Any]:
    tokens = sum(raw.count(c) for c in (b"{", b"[", b",", b":"))
    if tokens > limits.MAX_JSON_TOKENS:
        raise tally.error(
            f"the glTF JSON holds {tokens:,} tokens; the cap is {limits.MAX_JSON_TOKENS:,}"
        )
    text = decode_text(raw, tally.mesh)
    doc = parse_json(text, tally.mesh, what="glTF JSON")
    if not isinstance(doc, dict):
        raise tally.error("the glTF JSON is not an object")
    if "\\u0000" in text:  # the loader's strings end at a NUL
        raise tally.error("the glTF JSON holds a \\u0000 in a string")
    # A key given twice is refused by parse_json: the loader's parser takes the
    # first of two equal keys, json the last, so such a document could be
    # checked as one and loaded as another.
    return doc


class _Gltf:
    """The checks of one glTF document (of a .gltf or a GLB's JSON chunk)."""

    def __init__(self, doc: dict[str, Any], tally: Tally, body: int | None) -> None:
        self.doc, self.tally, self.body = doc, tally, body
        self.buffer_sizes: list[int] = []
        self.views: list[_View] = []
        self.counts: list[int] = []  # accessor counts
        self.decoded: list[int] = []  # bytes each accessor decodes to
        self.mesh_faces: list[int] = []
        self.mesh_parts: list[int] = []
        self.total_decoded = 0

    # -- reading the document

    def error(self, message: str, key: str | None = None) -> InputError:
        return self.tally.error(message, key=key)

    def array(self, key: str, where: dict[str, Any] | None = None, at: str = "") -> list[Any]:
        value = (self.doc if where is None else where).get(key, [])
        if not isinstance(value, list):
            raise self.error("not an array", key=f"{at}{key}")
        return value

    def objects(self, key: str) -> Iterator[tuple[str, dict[str, Any]]]:
        for i, item in enumerate(self.array(key)):
            if not isinstance(item, dict):
                raise self.error("not an object", key=f"{key}[{i}]")
            yield f"{key}[{i}]", item

    def integer(
        self, obj: dict[str, Any], key: str, where: str, *, default: int | None = None, low: int = 0
    ) -> int:
        value = obj.get(key, default)
        if value is None:
            raise self.error("missing", key=f"{where}.{key}")
        if not isinstance(value, int) or isinstance(value, bool) or not low <= value < 2**32:
            raise self.error(
                f"{value!r} is not a whole number in [{low}, 2^32)", key=f"{where}.{key}"
            )
        return value

    def index(self, obj: dict[str, Any], key: str, where: str, array: str, n: int) -> int | None:
        if key not in obj:
            return None
        value = self.integer(obj, key, where)
        if value >= n:
            raise self.error(
                f"{value} names no entry of {array} ({n} of them)", key=f"{where}.{key}"
            )
        return value

    # -- the checks, in the order the loader needs them

    def check(self) -> None:
        self.asset()
        self.buffers()
        self.buffer_views()
        self.accessors()
        self.images()
        self.meshes()
        self.tally.materials(len(self.array("materials")), key="materials")
        self.nodes()
        self.animations()
        self.tally.decoded(self.total_decoded)

    def asset(self) -> None:
        asset = self.doc.get("asset")
        version = asset.get("version") if isinstance(asset, dict) else None
        if not isinstance(version, str) or not version.startswith("2."):
            raise self.error(f"glTF version {version!r}: rsolc reads glTF 2.0", key="asset.version")
        for key in ("extensionsUsed", "extensionsRequired"):
            if _DRACO in self.array(key):
                raise self.error(
                    f"{_DRACO} is not read: export the mesh without Draco compression", key=key
                )

    def buffers(self) -> None:
        for i, (where, buf) in enumerate(self.objects("buffers")):
            length = self.integer(buf, "byteLength", where, default=0)
            uri = buf.get("uri")
            if uri is None:
                if i == 0 and self.body is not None:
                    if length > self.body:
                        raise self.error(
                            f"{length:,} bytes declared; the GLB's BIN chunk holds {self.body:,}",
                            key=f"{where}.byteLength",
                        )
                elif length > 0:
                    raise self.error("a buffer without a uri (and no GLB BIN chunk)", key=where)
            elif not isinstance(uri, str):
                raise self.error("not a string", key=f"{where}.uri")
            elif uri.startswith("data:"):
                decoded = _data_uri_bytes(uri, self, f"{where}.uri")
                if decoded != length:
                    raise self.error(
                        f"the data: URI holds {decoded:,} bytes; byteLength says {length:,}",
                        key=f"{where}.uri",
                    )
            else:
                _path, size = side_file(self.tally, uri, "buffer", key=f"{where}.uri", reads=length)
                if size < length:
                    raise self.error(
                        f"byteLength {length:,} but the file {uri!r} holds {size:,} bytes",
                        key=f"{where}.byteLength",
                    )
            self.buffer_sizes.append(length)

    def buffer_views(self) -> None:
        for where, view in self.objects("bufferViews"):
            buffer = self.index(view, "buffer", where, "buffers", len(self.buffer_sizes))
            if buffer is None:
                raise self.error("missing", key=f"{where}.buffer")
            offset = self.integer(view, "byteOffset", where, default=0)
            length = self.integer(view, "byteLength", where, low=1)
            stride = None
            if "byteStride" in view:
                stride = self.integer(view, "byteStride", where, low=4)
                if stride > 252:
                    raise self.error(f"{stride} is more than 252", key=f"{where}.byteStride")
            if offset + length > self.buffer_sizes[buffer]:
                raise self.error(
                    f"bytes {offset:,}..{offset + length:,} of buffer {buffer}, which holds "
                    f"{self.buffer_sizes[buffer]:,}",
                    key=where,
                )
            self.views.append(_View(buffer, offset, length, stride))

    def accessors(self) -> None:
        for where, acc in self.objects("accessors"):
            ctype = acc.get("componentType")
            kind = acc.get("type")
            if (
                not isinstance(ctype, int)
                or isinstance(ctype, bool)
                or ctype not in _COMPONENT_BYTES
            ):
                raise self.error(
                    f"{ctype!r} is not a glTF component type", key=f"{where}.componentType"
                )
            if not isinstance(kind, str) or kind not in _COMPONENTS:
                raise self.error(f"{kind!r} is not a glTF accessor type", key=f"{where}.type")
            count = self.integer(acc, "count", where, low=1)
            element = _COMPONENT_BYTES[ctype] * _COMPONENTS[kind]
            view = self.index(acc, "bufferView", where, "bufferViews", len(self.views))
            if view is not None:
                offset = self.integer(acc, "byteOffset", where, default=0)
                self.within(view, offset, count, element, where)
            if "sparse" in acc:
                self.sparse(acc["sparse"], count, element, f"{where}.sparse")
            self.counts.append(count)
            self.decoded.append(count * _COMPONENTS[kind] * 4)

    def within(self, view: int, offset: int, count: int, element: int, where: str) -> None:
        """``count`` elements of ``element`` bytes at ``offset`` into the view."""
        v = self.views[view]
        stride = v.stride or element
        end = offset + stride * (count - 1) + element
        if end > v.length:
            raise self.error(
                f"{count:,} elements of {element} bytes (stride {stride}) from byte {offset:,} "
                f"need {end:,} bytes; bufferView {view} holds {v.length:,}",
                key=where,
            )

    def sparse(self, sparse: Any, count: int, element: int, where: str) -> None:
        if not isinstance(sparse, dict):
            raise self.error("not an object", key=where)
        n = self.integer(sparse, "count", where, low=1)
        if n > count:
            raise self.error(f"{n:,} sparse values for {count:,} elements", key=f"{where}.count")
        for part, size in (("indices", None), ("values", element)):
            obj = sparse.get(part)
            if not isinstance(obj, dict):
                raise self.error("missing", key=f"{where}.{part}")
            at = f"{where}.{part}"
            view = self.index(obj, "bufferView", at, "bufferViews", len(self.views))
            if view is None:
                raise self.error("missing", key=f"{at}.bufferView")
            if size is None:
                ctype = obj.get("componentType")
                if (
                    not isinstance(ctype, int)
                    or isinstance(ctype, bool)
                    or ctype not in (5121, 5123, 5125)
                ):
                    raise self.error(f"{ctype!r} is not an index type", key=f"{at}.componentType")
                size = _COMPONENT_BYTES[ctype]
            self.within(view, self.integer(obj, "byteOffset", at, default=0), n, size, at)

    def images(self) -> None:
        total = 0
        for where, image in self.objects("images"):
            uri = image.get("uri")
            if isinstance(uri, str) and uri.startswith("data:"):
                total += _data_uri_bytes(uri, self, f"{where}.uri")
            elif isinstance(uri, str):
                maybe_side_file(self.tally, uri, "image", key=f"{where}.uri")
            elif uri is not None:
                raise self.error("not a string", key=f"{where}.uri")
            view = self.index(image, "bufferView", where, "bufferViews", len(self.views))
            if view is not None:
                total += self.views[view].length
        # The loader copies each image's bytes out of its buffer.
        self.tally.read(total, "the images' bytes", key="images")

    def meshes(self) -> None:
        vertices = parts = 0
        for where, mesh in self.objects("meshes"):
            faces = 0
            primitives = self.array("primitives", mesh, f"{where}.")
            for p, prim in enumerate(primitives):
                if not isinstance(prim, dict):
                    raise self.error("not an object", key=f"{where}.primitives[{p}]")
                f, v = self.primitive(prim, f"{where}.primitives[{p}]")
                faces, vertices = faces + f, vertices + v
            parts += len(primitives)
            self.tally.parts(parts, "primitives", key=where)
            self.tally.vertices(vertices, key=where)
            self.mesh_faces.append(faces)
            self.mesh_parts.append(len(primitives))
        self.tally.faces(sum(self.mesh_faces), key="meshes")

    def primitive(self, prim: dict[str, Any], where: str) -> tuple[int, int]:
        """(faces, vertex records) of one primitive; its decoded bytes counted."""
        extensions = prim.get("extensions")
        if isinstance(extensions, dict) and _DRACO in extensions:
            raise self.error(f"{_DRACO} is not read", key=f"{where}.extensions")
        attributes = prim.get("attributes")
        if not isinstance(attributes, dict) or "POSITION" not in attributes:
            raise self.error("a primitive without a POSITION attribute", key=f"{where}.attributes")
        decoded = self.attributes(attributes, f"{where}.attributes")
        position = self.index(
            attributes, "POSITION", f"{where}.attributes", "accessors", len(self.counts)
        )
        assert position is not None
        n_vertices = self.counts[position]
        targets = self.array("targets", prim, f"{where}.")
        for t, target in enumerate(targets):
            if not isinstance(target, dict):
                raise self.error("not an object", key=f"{where}.targets[{t}]")
            decoded += self.attributes(target, f"{where}.targets[{t}]")
        mode = self.integer(prim, "mode", where, default=4)
        if mode > 6:
            raise self.error(f"{mode} is not a primitive mode (0..6)", key=f"{where}.mode")
        if "material" in prim:
            self.index(prim, "material", where, "materials", len(self.array("materials")))
        indices = self.index(prim, "indices", where, "accessors", len(self.counts))
        n = n_vertices if indices is None else self.counts[indices]
        if indices is not None:
            decoded += self.decoded[indices]
        self.total_decoded += decoded
        self.tally.decoded(self.total_decoded, key=where)
        return _mode_faces(mode, n), n_vertices * (1 + len(targets))

    def attributes(self, attributes: dict[str, Any], where: str) -> int:
        """Bytes the loader decodes for a primitive's (or target's) attributes."""
        decoded = 0
        for name in attributes:
            if not name.startswith(_ATTRIBUTE_PREFIXES):
                continue  # not read by the loader
            if not _ATTRIBUTE.fullmatch(name):
                raise self.error(
                    "not an attribute the loader reads (POSITION, NORMAL, TANGENT, "
                    "TEXCOORD_0..7, COLOR_0..7, JOINTS_0..7, WEIGHTS_0..7)",
                    key=f"{where}.{name}",
                )
            acc = self.index(attributes, name, where, "accessors", len(self.counts))
            assert acc is not None
            decoded += self.decoded[acc]
        return decoded

    def node_list(self, obj: dict[str, Any], key: str, where: str, n: int) -> list[int]:
        """``obj[key]``: a list of node indices."""
        items = self.array(key, obj, f"{where}.")
        for k, item in enumerate(items):
            if not isinstance(item, int) or isinstance(item, bool) or not 0 <= item < n:
                raise self.error(f"{item!r} names no node", key=f"{where}.{key}[{k}]")
        return items

    def roots(self, n: int) -> list[int]:
        """The root nodes of the scene the loader builds (the default one)."""
        scenes = list(self.objects("scenes"))
        if not scenes:
            raise self.error("no scene (the loader needs one)", key="scenes")
        default = self.integer(self.doc, "scene", "glTF", default=0)
        if default >= len(scenes):
            raise self.error(f"{default} names no scene", key="scene")
        roots = [self.node_list(scene, "nodes", where, n) for where, scene in scenes]
        return roots[default]

    def nodes(self) -> None:
        """Node instances as the loader makes them: a node named by two
        parents (or twice by a scene) is built twice, with its meshes."""
        nodes = list(self.objects("nodes"))
        n = len(nodes)
        children = [self.node_list(node, "children", where, n) for where, node in nodes]
        order = _topological(children, self)
        count = [0] * n
        for root in self.roots(n):
            count[root] += 1
        for i in order:
            for kid in children[i]:
                count[kid] += count[i]
                if count[kid] > limits.MAX_NODES:
                    self.tally.nodes(count[kid], key=f"nodes[{kid}]")
        self.tally.nodes(sum(count), key="nodes")
        self.instances(nodes, count)

    def instances(self, nodes: list[tuple[str, dict[str, Any]]], count: list[int]) -> None:
        skins = list(self.objects("skins"))
        faces = bones = 0
        for (where, node), times in zip(nodes, count, strict=True):
            mesh = self.index(node, "mesh", where, "meshes", len(self.mesh_faces))
            skin = self.index(node, "skin", where, "skins", len(skins))
            if mesh is not None:
                faces += times * self.mesh_faces[mesh]
            if mesh is not None and skin is not None:
                joints = len(self.node_list(skins[skin][1], "joints", f"skins[{skin}]", len(nodes)))
                bones += times * joints * self.mesh_parts[mesh]
                ibm = self.index(
                    skins[skin][1],
                    "inverseBindMatrices",
                    f"skins[{skin}]",
                    "accessors",
                    len(self.counts),
                )
                if ibm is not None:
                    self.total_decoded += times * self.decoded[ibm]
        self.tally.faces(faces, key="nodes")
        self.tally.nodes(bones, "skin bones", key="skins")

    def animations(self) -> None:
        for where, animation in self.objects("animations"):
            samplers = self.array("samplers", animation, f"{where}.")
            sizes: list[int] = []
            for s, sampler in enumerate(samplers):
                at = f"{where}.samplers[{s}]"
                if not isinstance(sampler, dict):
                    raise self.error("not an object", key=at)
                size = 0
                for key in ("input", "output"):
                    acc = self.index(sampler, key, at, "accessors", len(self.counts))
                    size += 0 if acc is None else self.decoded[acc]
                sizes.append(size)
            for c, channel in enumerate(self.array("channels", animation, f"{where}.")):
                at = f"{where}.channels[{c}]"
                if not isinstance(channel, dict):
                    raise self.error("not an object", key=at)
                sampler = self.index(channel, "sampler", at, "samplers", len(sizes))
                self.total_decoded += 0 if sampler is None else sizes[sampler]
            self.tally.decoded(self.total_decoded, key=where)


def _topological(children: list[list[int]], gltf: _Gltf) -> list[int]:
    """The nodes, parents before children; a cycle, or a hierarchy deeper
    than limits.MAX_NODE_DEPTH, refused."""
    n = len(children)
    state = [0] * n  # 0 unseen, 1 on the current path, 2 done
    height = [0] * n  # levels of a done node's subtree
    post: list[int] = []
    for root in range(n):
        if state[root]:
            continue
        state[root] = 1
        path: list[tuple[int, Iterator[int]]] = [(root, iter(children[root]))]
        while path:
            node, kids = path[-1]
            kid = next(kids, None)
            if kid is None:
                height[node] = 1 + max((height[k] for k in children[node]), default=0)
                state[node] = 2
                post.append(node)
                path.pop()
                continue
            if state[kid] == 1:
                raise gltf.error(f"node {kid} is its own ancestor", key=f"nodes[{node}].children")
            if state[kid] == 0:
                state[kid] = 1
                path.append((kid, iter(children[kid])))
            if len(path) + (height[kid] if state[kid] == 2 else 0) > limits.MAX_NODE_DEPTH:
                raise gltf.error(
                    f"the node hierarchy is more than {limits.MAX_NODE_DEPTH} levels deep",
                    key=f"nodes[{node}]",
                )
    return post[::-1]


def _data_uri_bytes(uri: str, gltf: _Gltf, key: str) -> int:
    """Bytes a ``data:`` URI decodes to (as the loader decodes it)."""
    head, comma, payload = uri.partition(",")
    if not comma:
        raise gltf.error("a data: URI without a comma", key=key)
    if not head.endswith(";base64"):
        return len(payload.encode("utf-8"))
    if len(payload) % 4 or not _BASE64.fullmatch(payload):
        raise gltf.error(
            "not base64 data (the length is not a multiple of 4, or a bad character)", key=key
        )
    return len(payload) * 3 // 4 - payload[-2:].count("=")
