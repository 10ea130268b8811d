"""Radiometry stage: instrument and site profiles, the expected signal (Eq. 15–24)."""
