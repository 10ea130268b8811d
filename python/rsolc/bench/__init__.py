"""The benches of whole tasks (``rsolc bench``), one module per role:

* :mod:`rsolc.bench.fit_curve` — ``bench fit-curve``: blind fits of simulated
  recordings scored against their truth;
* :mod:`rsolc.bench.concealed` — recordings with one concealed effect (a
  registered effect at a strength from its registry entry, none, or a foreign
  thin cloud), kept only where the effect is concealed and detectable;
* :mod:`rsolc.bench.diagnose` — ``bench diagnose``: those recordings diagnosed
  blind, their rows and the summary;
* :mod:`rsolc.bench.dispatch` — the one dispatcher of bench tasks to local
  workers or a dask scheduler.

The modules are imported on use (``from rsolc.bench import diagnose``): nothing
here loads the fit, the classifier or dask.
"""
