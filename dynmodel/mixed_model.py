"""A linear mixed model with crossed, independent random effects, fitted by REML.

The ratings of a perceptual study need crossed random intercepts *and slopes* for participants
and speakers (:mod:`dynmodel.ratings`). statsmodels' ``MixedLM`` fits them (as variance
components of one all-encompassing group) but takes 15-25 s for a 600-trial study, too slow for
the simulation benchmark that shows the analysis keeps its 5 % (``benchmarks/bench_ratings.py``).
This module fits the same model with lme4's penalised-least-squares formulation (Bates, Mächler,
Bolker & Walker 2015, section 3): with ``y = Xβ + Zb + ε``, ``b ~ N(0, σ² Λ Λᵀ)`` and ``Λ``
diagonal (one relative SD ``θ_j`` per variance component), the REML criterion profiled over ``β``
and ``σ²`` is

    -2 ℓ_R(θ) = log|L|² + log|R_X|² + (n - p) (1 + log(2π r²(θ) / (n - p)))

where ``L Lᵀ = Λ Zᵀ Z Λ + I``, ``R_X`` is the Cholesky factor of the Schur complement of ``XᵀX``
and ``r²`` the penalised residual sum of squares. The few ``θ`` (one per component) are found by
bounded quasi-Newton (``θ ≥ 0``: a variance can be estimated as zero). ``tests/test_ratings.py``
checks estimates, standard errors and variances against statsmodels' ``MixedLM`` on the same data.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> g = np.repeat(np.arange(10), 20)
>>> y = 1.0 + rng.normal(0, 0.8, 10)[g] + rng.normal(size=200)
>>> fit = fit_crossed(y, np.ones((200, 1)), {"group": (g, np.ones(200))})
>>> round(float(fit.beta[0]), 1), fit.converged
(1.1, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.optimize as opt
from threadpoolctl import threadpool_limits

__all__ = ["CrossedFit", "fit_crossed"]


@dataclass
class CrossedFit:
    """REML fit of :func:`fit_crossed`.

    Attributes
    ----------
    beta : ndarray (p,)
        Fixed effects.
    cov_beta : ndarray (p, p)
        Their covariance (conditional on the variance estimates, as lme4's and statsmodels').
    variances : dict of str to float
        Variance of each random-effect component.
    scale : float
        Residual variance.
    converged : bool
        Whether the optimiser reported success.
    criterion : float
        The REML criterion ``-2 ℓ_R`` at the optimum.

    Examples
    --------
    >>> y = np.array([1.0, 1.2, 2.9, 3.1, 2.0, 2.2])
    >>> fit = fit_crossed(y, np.ones((6, 1)), {"g": ([0, 0, 1, 1, 2, 2], np.ones(6))})
    >>> fit.variances["g"] > fit.scale
    True
    """

    beta: np.ndarray
    cov_beta: np.ndarray
    variances: dict
    scale: float
    converged: bool
    criterion: float


def _design(components, n):
    """Random-effects design ``Z`` (n, q) and the component index of each of its columns."""
    cols, owner = [], []
    for j, (groups, covariate) in enumerate(components.values()):
        codes, index = np.unique(np.asarray(groups), return_inverse=True)
        z = np.zeros((n, len(codes)))
        z[np.arange(n), index] = np.asarray(covariate, dtype=float)
        cols.append(z)
        owner += [j] * len(codes)
    return np.hstack(cols), np.array(owner)


def _profiled(theta, products, owner, want_fit=False):
    """REML criterion at relative SDs ``theta`` from the cross products (Bates et al. 2015, eq. 31-34)."""
    ZtZ, ZtX, Zty, XtX, Xty, yty, n = products
    p = XtX.shape[0]
    lam = theta[owner]
    L = la.cholesky(lam[:, None] * ZtZ * lam[None, :] + np.eye(len(lam)), lower=True)
    cu = la.solve_triangular(L, lam * Zty, lower=True)
    RZX = la.solve_triangular(L, lam[:, None] * ZtX, lower=True)
    RX = la.cholesky(XtX - RZX.T @ RZX, lower=False)
    cb = la.solve_triangular(RX.T, Xty - RZX.T @ cu, lower=True)
    r2 = max(float(yty - cu @ cu - cb @ cb), 1e-300)  # the penalised residual sum of squares
    dof = n - p
    crit = (2 * np.log(np.diag(L)).sum() + 2 * np.log(np.abs(np.diag(RX))).sum()
            + dof * (1 + np.log(2 * np.pi * r2 / dof)))
    if not want_fit:
        return crit
    beta = la.solve_triangular(RX, cb, lower=False)
    sigma2 = r2 / dof
    cov = sigma2 * la.cho_solve((RX, False), np.eye(p))
    return crit, beta, cov, sigma2


def fit_crossed(y, X, components, maxiter=200) -> CrossedFit:
    """REML fit of ``y = Xβ + Σ_j Z_j b_j + ε`` with independent components ``b_j ~ N(0, σ_j² I)``.

    Parameters
    ----------
    y : array (n,)
    X : array (n, p)
        Fixed-effects design (full column rank).
    components : dict of str to (groups, covariate)
        One variance component per entry: a random coefficient of ``covariate`` (ones for an
        intercept, the level for a slope) for every distinct value of ``groups``.
    maxiter : int
        Iterations of the optimiser.

    Returns
    -------
    CrossedFit

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> g = np.repeat(np.arange(8), 10)
    >>> y = rng.normal(0, 1.0, 8)[g] + rng.normal(0, 0.5, 80)
    >>> fit = fit_crossed(y, np.ones((80, 1)), {"group": (g, np.ones(80))})
    >>> round(fit.scale, 1)
    0.2
    """
    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float)
    Z, owner = _design(components, len(y))
    products = (Z.T @ Z, Z.T @ X, Z.T @ y, X.T @ X, X.T @ y, float(y @ y), len(y))
    start = np.full(len(components), 0.5)
    # the matrices are small: one BLAS thread is faster, and spares a shared machine
    with threadpool_limits(1):
        res = opt.minimize(_profiled, start, args=(products, owner), method="L-BFGS-B",
                           bounds=[(0.0, None)] * len(components), options={"maxiter": int(maxiter)})
        crit, beta, cov, sigma2 = _profiled(res.x, products, owner, want_fit=True)
    variances = {name: float(sigma2 * t ** 2) for name, t in zip(components, res.x)}
    return CrossedFit(beta=beta, cov_beta=cov, variances=variances, scale=float(sigma2),
                      converged=bool(res.success), criterion=float(crit))
