"""Bézier polynomials of the virtual constraints ([Morris06], eqs. 10-12).

A Bézier polynomial of degree M with control points alpha_0..alpha_M (one row per output)
takes the boundary values of eq. (12): ``b(0) = alpha_0``, ``b'(0) = M (alpha_1 - alpha_0)``,
``b'(1) = M (alpha_M - alpha_{M-1})``, ``b(1) = alpha_M``. The controller evaluates it once per
control period, so :func:`bezier_coefficients` converts the control points to monomial
coefficients once and :func:`bezier_eval` evaluates them.
"""

from __future__ import annotations

from math import comb

import numpy as np


def bezier_coefficients(alpha: np.ndarray) -> np.ndarray:
    """Monomial coefficients of a Bézier polynomial and its first two derivatives.

    Returns C of shape (3 k, M + 1) such that ``C @ (1, s, ..., s^M)`` stacks the value, the
    first and the second derivative with respect to s."""
    alpha = np.asarray(alpha, dtype=float)
    k, m1 = alpha.shape
    m = m1 - 1
    # Bernstein basis in monomials: B_{i,m}(s) = sum_j (-1)^(j-i) C(m,j) C(j,i) s^j
    basis = np.zeros((m1, m1))
    for i in range(m1):
        for j in range(i, m1):
            basis[i, j] = (-1) ** (j - i) * comb(m, j) * comb(j, i)
    c0 = alpha @ basis
    c1 = np.zeros_like(c0)
    c1[:, :-1] = c0[:, 1:] * np.arange(1, m1)
    c2 = np.zeros_like(c0)
    c2[:, :-1] = c1[:, 1:] * np.arange(1, m1)
    return np.vstack([c0, c1, c2])


def bezier_eval(coeffs: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, d/ds, d2/ds2 from :func:`bezier_coefficients`."""
    m1 = coeffs.shape[1]
    pw = [1.0]
    for _ in range(m1 - 1):
        pw.append(pw[-1] * s)
    out = coeffs @ np.array(pw)
    k = len(out) // 3
    return out[:k], out[k : 2 * k], out[2 * k :]


def bezier(alpha: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bézier polynomial with control points ``alpha`` (k x (M+1)) at ``s``: value, d/ds, d2/ds2."""
    return bezier_eval(bezier_coefficients(alpha), float(s))
