"""Store the out-of-distribution reference (rsolc.ml.ood) in a model's sidecar.

`rsolc train` does this itself; this script adds it to a model trained
before it did, from a dataset drawn like its training set (same
configuration and seed: its curves are the training curves):

    .venv/bin/python scripts/attach_reference.py models/rsolc.keras train30k.h5
    .venv/bin/python scripts/attach_reference.py models/paper.keras data.h5
"""

from __future__ import annotations

import argparse

from rsolc.ml.training import attach_reference


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("dataset")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    print(f"wrote {attach_reference(args.model, args.dataset, seed=args.seed)}")


if __name__ == "__main__":
    main()
