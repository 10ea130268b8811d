"""Cost of each optional physics effect: the pipeline with and without it.

Times ``simulate_block`` (pass geometry, attitude, kernel, signal chain,
noise) for the same curves of the default configuration, on one thread,
with no effect and with each registered effect at its defaults (away from a
no-op where the default is one), best of ``--repeat``; the ratio is with /
without, in the same run.

Usage: .venv/bin/python benchmarks/bench_effects.py [--curves 200] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any

from rsolc.dataset.block import simulate_block
from rsolc.dataset.draws import SimulationConfig, usable_passes
from rsolc.dataset.jobs import _load, prepare_job
from rsolc.physics import known_effects
from timing import best_time, machine

#: Settings that are not a no-op (time_offset's default is 0 s).
SETTINGS = {"time_offset": {"offset_s": 0.1}}
#: Effects whose first call does one-off work (kept for the life of the
#: process): warmed up before timing, reported apart.
ONE_OFF = {"self_shadowing": "visibility masks"}


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--curves", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    state = _load(prepare_job())
    base = SimulationConfig(n_curves=args.curves, seed=1)
    usable = usable_passes(state["catalog"], base.duration_s)

    def run(cfg: SimulationConfig) -> float:
        def block() -> object:
            return simulate_block(
                0,
                args.curves,
                cfg,
                state["catalog"],
                state["model"],
                state["telescope"],
                state["site"],
                usable=usable,
                threads=1,
            )

        block()  # warm-up
        return best_time(block, args.repeat)

    out: dict[str, Any] = {"machine": machine(), "curves": args.curves, "none_s": run(base)}
    for name, effect in known_effects().items():
        setting = effect.setting(None, **SETTINGS.get(name, {}))
        t = run(dataclasses.replace(base, effects=(setting,)))
        out[name] = {"setting": str(setting), "s": t, "ratio": t / out["none_s"]}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{args.curves} curves x {base.n_samples} samples, one thread, best of {args.repeat}")
    print(f"  {'no effect':<24} {out['none_s']:.3f} s")
    for name in known_effects():
        r = out[name]
        print(f"  {r['setting']:<24} {r['s']:.3f} s   ratio {r['ratio']:.2f}x")
    print(f"  ({out['machine']})")


if __name__ == "__main__":
    main()
