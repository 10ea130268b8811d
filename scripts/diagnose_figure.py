"""The README's diagnose figure: bench recording INDEX of SEED (a concealed
effect, drawn as ``rsolc bench diagnose`` draws it), diagnosed blind with its
true attitude kept, plotted by ``rsolc diagnose --plot``'s figure.

Usage: .venv/bin/python scripts/diagnose_figure.py SEED INDEX OUT.png
"""

from __future__ import annotations

import json
import sys

from rsolc.bench import diagnose as bench
from rsolc.diagnosis import diagnose
from rsolc.plots.diagnose import plot_diagnosis


def main(seed: int, index: int, out: str) -> None:
    bench.init(seed, "metadata", (1, 10, 2))
    d, _, problem, truth = bench.simulate_truth(index)
    report, arrays = diagnose(
        problem, attitude="metadata", maneuver=d.maneuver, axis=d.axis, initial=d.initial
    )
    plot_diagnosis(report, arrays, out)
    doc = report.to_dict()
    print(
        json.dumps(
            {
                "truth": truth.case,
                "params": truth.setting.values if truth.setting else {},
                "detectability": truth.detectability,
                "effects": doc["effects"],
                "anomalies": doc["anomalies"],
                "chi2_dof": [report.chi2_dof_before, report.chi2_dof_after],
            },
            indent=1,
            default=str,
        )
    )


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3])
