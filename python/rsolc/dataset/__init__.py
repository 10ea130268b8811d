"""Datasets: what a simulated curve draws and how it is stored.

Per-curve draws, the simulate block, jobs (workers, dask), the HDF5 store, ECSV recordings.
"""
