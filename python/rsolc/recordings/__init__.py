"""Observed and recorded light curves: the formats rsolc reads (its own ECSV,
plain CSV of counts or magnitudes, Mini-MegaTORTORA native and CARA tracks)
behind one :func:`read_recording`, and the one step from a recording to a fit
problem (:func:`recording_problem`)."""
