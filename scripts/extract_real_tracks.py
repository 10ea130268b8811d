"""Copy a few Mini-MegaTORTORA tracks verbatim from the CARA-derived tables.

The rows of the chosen tracks are copied unchanged (header included) from
../shared/data/real/light_curves/mmt_cara_constellations/ into
data/real/mmt_cara_tracks.csv (NASA Open Source Agreement; provenance in
data/real/README.md). Rerun to rebuild the file:

    .venv/bin/python scripts/extract_real_tracks.py
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT.parent / "shared" / "data" / "real" / "light_curves" / "mmt_cara_constellations"
#: (table, track id): the longest track of each constellation, and one shorter.
TRACKS = (
    ("OneWeb_MMT_2021.csv", "18919943"),  # 146 s, six channels
    ("StarLink_VisorSat_MMT_2021.csv", "18905819"),  # 65 s
    ("Iridium_2ndGen_MMT_2021.csv", "18909113"),  # 84 s
    ("Iridium_2ndGen_MMT_2021.csv", "18909283"),  # 27 s
)


def main() -> None:
    out = ROOT / "data" / "real" / "mmt_cara_tracks.csv"
    header = None
    rows: list[str] = []
    for table, track in TRACKS:
        lines = (SOURCE / table).read_text(encoding="utf-8").splitlines()
        if header is None:
            header = lines[0]
        elif lines[0] != header:
            sys.exit(f"{table}: another header")
        col = header.split(",").index("mmt_track_id")
        picked = [ln for ln in lines[1:] if ln.split(",")[col] == track]
        if not picked:
            sys.exit(f"{table}: no track {track}")
        rows += picked
    assert header is not None
    out.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    print(f"wrote {out} ({len(rows)} rows)")


if __name__ == "__main__":
    main()
