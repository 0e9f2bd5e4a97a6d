"""`bench.astro.numpy_lapack`: numpy's own dgesv called from a compiled kernel gives
`numpy.linalg.inv`'s doubles bit for bit (the reference is numpy itself)."""

import numpy as np
import pytest

from bench.astro import numpy_lapack


def test_found_whenever_numpy_bundles_scipy_openblas():
    """numpy's wheels from PyPI bundle scipy-openblas (numpy.__config__ says so): then the
    fast path must be active, not silently replaced by the fallback."""
    lapack = np.__config__.CONFIG["Build Dependencies"]["lapack"]["name"]
    assert numpy_lapack.AVAILABLE or lapack != "scipy-openblas"


@pytest.mark.skipif(not numpy_lapack.AVAILABLE, reason="numpy without its bundled OpenBLAS")
def test_inverse_equals_numpy_inv_bit_for_bit():
    """Covariance-like S (symmetric positive definite over 12 decades of scale, and slightly
    asymmetric ones, as a Joseph-form P + R is), 6x6 and other sizes."""
    rng = np.random.default_rng(3)
    for k in range(3000):
        n = 6 if k % 3 else int(rng.integers(1, 10))
        A = rng.standard_normal((n, n)) * rng.uniform(1e-6, 1e6, n)
        S = A @ A.T + np.diag(rng.uniform(1e-4, 10.0, n))
        if k % 2:
            S = S + 1e-9 * np.abs(S).max() * rng.standard_normal((n, n))
        S_inv, info = numpy_lapack.inv(S)
        assert info == 0
        assert np.array_equal(S_inv, np.linalg.inv(S)), (k, n)


@pytest.mark.skipif(not numpy_lapack.AVAILABLE, reason="numpy without its bundled OpenBLAS")
def test_singular_matrix_reports_info():
    S = np.ones((6, 6))
    assert numpy_lapack.inv(S)[1] > 0
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.inv(S)
