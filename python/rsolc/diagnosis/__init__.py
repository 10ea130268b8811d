"""Diagnosis: where a recording departs from the model, which registered physics
(or mis-set parameter) explains it, the fit with it, and what stays unexplained
(docs/physics.md §22).

The rooms, each importing only those above it in this list: ``state`` (a
model of the recording and its fit), ``locate`` (residuals, located
intervals), ``evidence`` (covariates and their relations), ``candidates``
(what is tried), ``refit`` (a candidate fitted), ``baseline``, ``report``
(the typed report, its summary), ``explain`` (the rounds), ``diagnose``
(the steps in order).
"""

from rsolc.diagnosis.diagnose import diagnose
from rsolc.diagnosis.report import DiagnosisArrays, DiagnosisReport, summary_lines

__all__ = ["DiagnosisArrays", "DiagnosisReport", "diagnose", "summary_lines"]
