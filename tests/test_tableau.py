"""Order conditions of the Dormand–Prince 5(4) tableau and its dense output.

The conditions are generated from rooted trees (Hairer, Nørsett & Wanner I,
Sect. II.2, Theorem 2.13): a method has order p iff
``b . Phi(tau) = 1 / gamma(tau)`` for every rooted tree with at most p nodes.
Generating the trees, instead of listing the 17 conditions by hand, keeps the
check independent of the tableau's own derivation.
"""

from fractions import Fraction
from functools import lru_cache
from itertools import combinations_with_replacement

import numpy as np
import pytest

from granflow_fast.integrate import tableau
from granflow_fast.integrate.tableau import A, B, C, E, P


@lru_cache(maxsize=None)
def trees(order):
    """All rooted trees with ``order`` nodes, each a sorted tuple of subtrees."""
    if order == 1:
        return ((),)
    found = set()
    # Split the order - 1 non-root nodes into subtrees in every way.
    for parts in _partitions(order - 1):
        pools = [trees(p) for p in parts]
        for choice in _products(pools, parts):
            found.add(tuple(sorted(choice)))
    return tuple(sorted(found))


def _partitions(n, largest=None):
    largest = n if largest is None else largest
    if n == 0:
        yield ()
        return
    for k in range(min(n, largest), 0, -1):
        for rest in _partitions(n - k, k):
            yield (k,) + rest


def _products(pools, parts):
    # Equal parts draw from the same pool: use combinations with replacement
    # so that permutations of equal-sized subtrees are not counted twice.
    if not parts:
        yield ()
        return
    k = parts[0]
    count = parts.count(k)
    for group in combinations_with_replacement(pools[0], count):
        for rest in _products(pools[count:], parts[count:]):
            yield group + rest


def size(tree):
    return 1 + sum(size(child) for child in tree)


def gamma(tree):
    out = size(tree)
    for child in tree:
        out *= gamma(child)
    return out


def phi(tree, a):
    """Stage vector of the elementary weight of ``tree`` for matrix ``a``."""
    out = np.ones(a.shape[0])
    for child in tree:
        out = out * (a @ phi(child, a))
    return out


def full_a():
    """The 7x7 stage matrix including the FSAL stage (row 7 = B)."""
    a = np.zeros((7, 7))
    a[:6, :5] = A
    a[6, :6] = B
    return a


def test_tree_counts():
    # Number of rooted trees with 1..5 nodes (OEIS A000081).
    assert [len(trees(k)) for k in range(1, 6)] == [1, 1, 2, 4, 9]


def test_shapes_and_sums():
    assert A.shape == (6, 5) and B.shape == (6,) and C.shape == (6,)
    assert E.shape == (7,) and P.shape == (7, 4)
    assert tableau.N_STAGES == 6
    assert abs(B.sum() - 1) < 1e-15
    np.testing.assert_allclose(A.sum(axis=1), C, rtol=0, atol=1e-15)
    assert abs(E.sum()) < 1e-15
    # Explicit method: nothing on or above the diagonal.
    assert np.all(np.triu(np.hstack([A, np.zeros((6, 1))])) == 0)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_fifth_order_weights(order):
    a = full_a()
    b = np.append(B, 0.0)
    for tree in trees(order):
        assert b @ phi(tree, a) == pytest.approx(1 / gamma(tree), abs=1e-14)


def test_embedded_fourth_order():
    a = full_a()
    b_hat = np.append(B, 0.0) - E
    for order in range(1, 5):
        for tree in trees(order):
            assert b_hat @ phi(tree, a) == pytest.approx(1 / gamma(tree),
                                                         abs=1e-14)
    # ... and not 5th order, otherwise the error estimate would vanish.
    defects = [abs(b_hat @ phi(t, a) - 1 / gamma(t)) for t in trees(5)]
    assert max(defects) > 1e-5


def test_error_estimate_uses_the_fsal_stage():
    # The 7th stage, f(t + h, y_new), has node sum(B) = 1 and enters only the
    # error estimate and the dense output, never the 5th-order solution.
    assert E[6] != 0 and np.all(P[6, 1:] != 0)
    assert C[-1] == 1 and B[1] == 0 and E[1] == 0


def test_dense_output_matrix():
    b = np.append(B, 0.0)
    # sigma = 1 reproduces the step: sum_j P[:, j] = b.
    np.testing.assert_allclose(P.sum(axis=1), b, rtol=0, atol=1e-15)
    # dy/dsigma at sigma = 0 is h * f(t_old): only the first stage.
    np.testing.assert_array_equal(P[:, 0], np.eye(7)[0])
    # Stage 1 is not in the interpolant (b[1] = 0): _dense.dense_coefficients
    # leaves out row 1 and column 0 below row 0.
    np.testing.assert_array_equal(P[1], 0.0)
    # Continuous weights b(sigma) satisfy the order conditions up to order 4:
    # b(sigma) . Phi(tau) = sigma**|tau| / gamma(tau).
    a = full_a()
    for sigma in (0.1, 0.37, 0.5, 0.8):
        b_sigma = P @ sigma ** np.arange(1, 5)
        for order in range(1, 5):
            for tree in trees(order):
                assert b_sigma @ phi(tree, a) == pytest.approx(
                    sigma ** order / gamma(tree), abs=1e-14)


def test_values_are_scipys():
    from scipy.integrate import RK45
    for name in "ABCEP":
        np.testing.assert_array_equal(getattr(tableau, name),
                                      getattr(RK45, name))


def test_nodes_are_rational_as_published():
    # Dormand & Prince (1980): c = (0, 1/5, 3/10, 4/5, 8/9, 1).
    expected = [Fraction(0), Fraction(1, 5), Fraction(3, 10), Fraction(4, 5),
                Fraction(8, 9), Fraction(1)]
    assert [float(x) for x in expected] == list(C)
