"""Diagnosis: where a recording departs from the model, which registered physics
(or mis-set parameter) explains it, the fit with it, and what stays unexplained
(docs/physics.md §22)."""

from rsolc.diagnosis.diagnose import diagnose, summary_lines

__all__ = ["diagnose", "summary_lines"]
