"""What classify makes of real Mini-MegaTORTORA tracks: a summary table.

Runs ``rsolc classify --json`` on the CARA-derived MMT tables (the
workplace's shared/data copy by default) and prints, per constellation,
how many tracks were classified or refused, the classes given and how many
were flagged as unlike the training data, by flag:

    .venv/bin/python scripts/classify_real_tracks.py [TABLE.csv ...]
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data" / "real" / "light_curves" / "mmt_cara_constellations"
TABLES = ("StarLink_VisorSat_MMT_2021.csv", "OneWeb_MMT_2021.csv", "Iridium_2ndGen_MMT_2021.csv")


def main() -> None:
    files = [Path(a) for a in sys.argv[1:]] or [SHARED / t for t in TABLES]
    print("| table | tracks | classified | refused | classes | flagged | flags |")
    print("|---|---|---|---|---|---|---|")
    for f in files:
        res = subprocess.run(
            [sys.executable, "-m", "rsolc_cli.main", "classify", str(f), "--json"],
            capture_output=True,
            text=True,
            check=False,
        )
        rows = json.loads(res.stdout)
        ok = [r for r in rows if "error" not in r]
        refused = Counter(
            "shorter than 20 s" if "at least 20 s" in r["error"] else r["error"][-60:]
            for r in rows
            if "error" in r
        )
        classes = Counter(r["class"] for r in ok)
        flagged = [r for r in ok if r["unlike_training"]]
        flags = Counter(fl["flag"] for r in ok for fl in r["flags"])
        print(
            f"| {f.name} | {len(rows)} | {len(ok)} | "
            + ", ".join(f"{n} {k}" for k, n in refused.items())
            + " | "
            + ", ".join(f"{k} {n}" for k, n in sorted(classes.items()))
            + f" | {len(flagged)} | "
            + ", ".join(f"{k} {n}" for k, n in sorted(flags.items()))
            + " |"
        )


if __name__ == "__main__":
    main()
