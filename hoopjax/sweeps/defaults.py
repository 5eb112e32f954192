"""The failure-probability estimators' defaults, in one place (no JAX import: the command line
reads them for ``--help``)."""

#: Monte-Carlo rollouts of ``hoopjax falsify --probability``.
MC_ROLLOUTS = 100_000
#: Cross entropy: points per level, points of the final estimate, elite fraction, most levels.
CE_SAMPLES, CE_FINAL, CE_ELITE, CE_LEVELS = 2000, 20000, 0.1, 12
