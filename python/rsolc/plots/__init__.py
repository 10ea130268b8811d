"""Figures (PNG or PDF by the output's suffix), written atomically."""
