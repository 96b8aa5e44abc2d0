"""Exact zero-order-hold discretization with numpy alone (no scipy): the matrix exponential by
scaling and squaring of its Taylor series, and the controllable canonical realization of a
transfer function. The same constructions as the Rust `lti` crate, computed independently.
"""

import numpy as np


def expm(m: np.ndarray) -> np.ndarray:
    """exp(m) for a small square matrix: scale by 2^-s until the norm is <= 1/2, sum the Taylor
    series until its terms vanish in double precision, then square s times."""
    norm = np.linalg.norm(m, 1)
    s = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    a = m / 2.0**s
    term = np.eye(m.shape[0])
    total = term.copy()
    for k in range(1, 40):
        term = term @ a / k
        total = total + term
        if np.abs(term).max() <= 1e-18 * np.abs(total).max():
            break
    for _ in range(s):
        total = total @ total
    return total


def zoh(a: np.ndarray, b: np.ndarray, dt_s: float):
    """(Ad, Bd) of x' = A x + B u with u held over dt: exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a * dt_s
    aug[:n, n:] = b * dt_s
    e = expm(aug)
    return e[:n, :n], e[:n, n:]


def realize(numerator, denominator):
    """Controllable canonical (A, B, C, D) of num(s)/den(s), coefficients highest power first,
    proper (deg num <= deg den): x1' = -a1 x1 - ... - an xn + u, x(i+1)' = x(i)."""
    den = np.asarray(denominator, dtype=float)
    num = np.asarray(numerator, dtype=float)
    if den.size < 1 or den[0] == 0.0 or num.size > den.size:
        raise ValueError("expected a proper transfer function with a non-zero leading denominator coefficient")
    lead = den[0]
    den = den / lead
    num = np.concatenate([np.zeros(den.size - num.size), num / lead])
    n = den.size - 1
    d = num[0]
    a = np.zeros((n, n))
    a[0, :] = -den[1:]
    a[1:, :-1] = np.eye(n - 1) if n > 1 else a[1:, :-1]
    b = np.zeros((n, 1))
    if n > 0:
        b[0, 0] = 1.0
    c = (num[1:] - d * den[1:]).reshape(1, n)
    return a, b, c, np.array([[d]])
