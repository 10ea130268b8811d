"""Write the shipped box-wing satellite mesh, data/meshes/box_wing.obj.

A 1 m aluminium cube bus with one 2 m x 1 m solar wing along +y, 0.2 m from
the bus, 4 cm thick: two closed boxes, non-convex together (the bus shadows
the wing and the wing the bus), with the shipped material table's names.
rsolc's own shape (rsolc.reflectance.shapes.box_wing_obj), so no third-party
licence applies.

Usage: .venv/bin/python scripts/make_box_wing.py [OUTPUT]
"""

from __future__ import annotations

import sys
from pathlib import Path

from rsolc.reflectance.shapes import box_wing_obj

if __name__ == "__main__":
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "data/meshes/box_wing.obj")
    out.write_text(box_wing_obj(), encoding="utf-8")
    print(f"wrote {out}")
