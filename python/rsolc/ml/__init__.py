"""Machine learning: classify a light curve's attitude status.

Preprocessing, architectures, training, evaluation, the C++ classifier and its export.
"""
