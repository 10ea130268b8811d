"""Geometry stage: where the satellite, the Sun and the observer are.

TLEs, frames, propagation, pass search, the pass catalogue, the Earth's shadow.
"""
