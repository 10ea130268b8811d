"""Reflectance stage: the satellite model and its materials.

Mesh + material table, BRDF measurements and the baseline BRDFs (ABg, Phong).
"""
