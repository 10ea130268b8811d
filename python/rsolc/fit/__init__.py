"""Fitting: particle-swarm seeding, PRAXIS refinement and the BRDF fit."""
