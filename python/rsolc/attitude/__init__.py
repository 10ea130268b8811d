"""Attitude stage: how the body is oriented at each sample.

An attitude model turns observation-frame directions into mesh-frame ones.
"""
