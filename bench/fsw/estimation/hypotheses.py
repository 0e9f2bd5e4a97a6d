"""Starting attitudes for a bank of rival filters at a lost-in-space start.

A magnetometer-only filter started far from the truth can lock onto a wrong attitude with
a small covariance (docs/estimation.md). Started from several attitudes that cover the
rotation group, at least one starts within the distance from which a single filter is
known to converge (90°: tests/test_mag_mekf.py), and the innovation likelihood picks it
(`MagMekfState.neg_log_likelihood`).

The sets are rotation groups of regular solids, so they cover SO(3) evenly:
- 4: the identity and the half-turns about the body axes (Klein four-group); every attitude
  is within 120° of one of them;
- 12: the rotations of the regular tetrahedron, whose unit quaternions are the 24 Hurwitz
  units ±1, ±i, ±j, ±k, ½(±1 ± i ± j ± k) up to sign; every attitude is within 90°
  (the 24-cell's deep holes, (±1, ±1, 0, 0)/√2 and permutations, are 45° from the nearest
  unit, a 90° rotation; Conway & Smith, "On Quaternions and Octonions", 2003, §3.5).
"""

import itertools

import numpy as np

HYPOTHESIS_COUNTS = (1, 4, 12)


def attitude_hypotheses(n: int) -> np.ndarray:
    """(n, 4) unit quaternions (scalar first), the identity first; n in HYPOTHESIS_COUNTS."""
    if n not in HYPOTHESIS_COUNTS:
        raise ValueError(f"number of attitude hypotheses must be one of {HYPOTHESIS_COUNTS}, "
                         f"got {n!r}")
    qs = list(np.eye(4))
    if n == 12:
        qs += [0.5 * np.array((1.0,) + signs) for signs in itertools.product((1.0, -1.0),
                                                                               repeat=3)]
    return np.array(qs[:n])
