"""Default search of ``fit-curve`` (no imports: the CLI reads it for --help).

Six swarms of 40 particles × 30 iterations: chosen on the validation seed 7
(8 tumbling curves) over three swarms × 60 iterations at the same swarm
cost, χ²/dof within 0.9–1.1 in 6 of 8 against 2 of 8 (benchmarks/RESULTS.md;
seed 5, on which the figures are reported, was not used to choose).
"""

CURVE_SWARMS = 6
CURVE_PARTICLES = 40
CURVE_ITERATIONS = 30
