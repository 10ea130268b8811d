"""Noise stage: sensor noise and digitisation (Eq. 25–27)."""

from __future__ import annotations

from rsolc.noise.counts import digital_counts

__all__ = ["digital_counts"]
