"""Gaussian emission densities: covariance forms, their checks, and scoring.

Covariances follow hmmlearn's four types. The *compact* form is what is
stored and fitted, one array per type:

=============  =======================================
spherical      (n_components,)
diag           (n_components, n_features)
full           (n_components, n_features, n_features)
tied           (n_features, n_features)
=============  =======================================

and the *full* form, (n_components, n_features, n_features) for every type,
is what hmmlearn's public ``covars_`` property returns.

Scoring. A Gaussian log-density is a quadratic polynomial in x, so with the
features ``phi(x) = (quadratic terms of x - x0, x - x0, 1)`` the
log-densities of any number of states, of any covariance types, are one
matmul ``phi(X) @ weights``. The weight matrix is computed once from the
means and the Cholesky factors of the covariances (precision, log-det).
One :class:`GaussianTable` scores a model's batch in fit/score/decode, and
the newest sample under a whole bank of models in the streaming scorer.

The price of the expanded quadratic is cancellation: the absolute error of a
log-density is about ``1e-16 * |x - x0|**2 / smallest variance``. Centring
at ``x0``, the mean of the state means, keeps that near 1e-13 nats for the
gaze features here (values in [0, 1], variances floored at 1e-3).
"""

import numpy as np

COVARIANCE_TYPES = ("spherical", "diag", "full", "tied")
_LOG_2PI = np.log(2.0 * np.pi)
_SERIAL = 1 << 17   # m * n * k of one BLAS call, below OpenBLAS's threading threshold (2**18)


def matmul_serial(a, b):
    """`a @ b` for 2-D arrays, split so that no BLAS call starts threads.

    OpenBLAS runs a product with m * n * k >= 2**18 on all cores. For the
    skinny products here (samples x a few states) the threads cost more than
    they save, and their spinning afterwards slows the many small calls of
    the recursions: fit ran 2.5x slower on 2 busy cores. Splitting along the
    longest dimension keeps every call serial.
    """
    (m, k), n = a.shape, b.shape[1]
    if m * n * k < _SERIAL:
        return a @ b
    longest = max(m, n, k)
    if longest == m:
        step = max(1, _SERIAL // (n * k))
        return np.concatenate([a[i:i + step] @ b for i in range(0, m, step)], axis=0)
    if longest == n:
        step = max(1, _SERIAL // (m * k))
        return np.concatenate([a @ b[:, i:i + step] for i in range(0, n, step)], axis=1)
    step = max(1, _SERIAL // (m * n))
    out = a[:, :step] @ b[:step]
    for i in range(step, k, step):
        out += a[:, i:i + step] @ b[i:i + step]
    return out


def compact_shape(covariance_type, n_components, n_features):
    return {
        "spherical": (n_components,),
        "diag": (n_components, n_features),
        "full": (n_components, n_features, n_features),
        "tied": (n_features, n_features),
    }[covariance_type]


def n_features_of(covars, covariance_type):
    """n_features implied by compact covariances (None for spherical)."""
    return None if covariance_type == "spherical" else covars.shape[-1]


def full_covars(covars, covariance_type, n_components, n_features):
    """Compact -> full form (n_components, n_features, n_features)."""
    if covariance_type == "full":
        return covars.copy()
    if covariance_type == "tied":
        return np.repeat(covars[None], n_components, axis=0)
    diag = covars if covariance_type == "diag" else np.repeat(covars[:, None], n_features, 1)
    return diag[:, :, None] * np.eye(n_features)


def _from_full(c, covariance_type, name):
    """The compact form of full-form covariances, if they have the type's structure."""
    if covariance_type == "full":
        return c
    if covariance_type == "tied":
        if not np.array_equal(c, np.broadcast_to(c[0], c.shape)):
            raise ValueError(f"{name}: 'tied' covariances given per state must be equal")
        return c[0]
    d = np.diagonal(c, axis1=1, axis2=2)
    if np.count_nonzero(c) != np.count_nonzero(d):
        raise ValueError(f"{name}: {covariance_type!r} covariances given as matrices must be "
                         f"diagonal")
    if covariance_type == "spherical":
        if not np.array_equal(d, np.broadcast_to(d[:, :1], d.shape)):
            raise ValueError(f"{name}: 'spherical' covariances given as matrices must be "
                             f"multiples of I")
        return d[:, 0].copy()
    return d.copy()


def check_covars(covars, covariance_type, n_components, n_features=None, name="covars_"):
    """Validated compact covariances from the compact or the full form.

    Raises ValueError naming ``name`` and what is wrong. ``n_features`` may be
    None when not yet known (covariances set before means).
    """
    if covariance_type not in COVARIANCE_TYPES:
        raise ValueError(f"covariance_type must be one of {COVARIANCE_TYPES}, got "
                         f"{covariance_type!r}")
    try:
        c = np.array(covars, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} is not a float array ({e})") from None
    if (covariance_type == "spherical" and c.ndim >= 2 and c.shape[0] == n_components
            and c.size == n_components):
        # one variance per state, as (n, 1) or (n, 1, 1, 1): hmmlearn takes these
        c = c.reshape(n_components)
    nf = n_features if n_features is not None else (c.shape[-1] if c.ndim >= 2 else None)
    if nf is not None and covariance_type != "full" and c.shape == (n_components, nf, nf):
        c = _from_full(c, covariance_type, name)
    expected = compact_shape(covariance_type, n_components, "n_features" if nf is None else nf)
    if c.shape != expected:
        forms = f"{expected}" + (f" or {(n_components, nf, nf)}" if nf is not None else "")
        raise ValueError(f"{name} has shape {c.shape}, expected {forms} "
                         f"for covariance_type={covariance_type!r}")
    bad = np.argwhere(~np.isfinite(c))
    if bad.size:
        raise ValueError(f"{name}{bad[0].tolist()} is {c[tuple(bad[0])]}")
    if covariance_type in ("spherical", "diag"):
        bad = np.argwhere(c <= 0)
        if bad.size:
            raise ValueError(f"{name}{bad[0].tolist()} = {c[tuple(bad[0])]} is not positive")
        return c
    mats = c.reshape((-1,) + c.shape[-2:])
    for k, s in enumerate(mats):
        label = f"{name} state {k}" if covariance_type == "full" else name
        if not np.allclose(s, s.T, rtol=1e-8, atol=1e-12 * np.abs(s).max()):
            raise ValueError(f"{label} is not symmetric")
        try:
            np.linalg.cholesky(s)
        except np.linalg.LinAlgError:
            raise ValueError(f"{label} is not positive definite "
                             f"(smallest eigenvalue {np.linalg.eigvalsh(s)[0]:.3g})") from None
    return 0.5 * (c + np.swapaxes(c, -1, -2))


def floor_covars(covars, covariance_type, min_covar):
    """Covariances with every eigenvalue >= min_covar.

    For diagonal types this clips the variances. For full matrices it clips
    the eigenvalues, which gives the Gaussian-likelihood maximiser under the
    constraint Sigma >= min_covar * I (so EM stays monotone), and keeps the
    matrix positive definite however few samples a state had. Matrices that
    already satisfy the floor are returned bit for bit.
    """
    if covariance_type in ("spherical", "diag"):
        return np.maximum(covars, min_covar)
    mats = covars.reshape((-1,) + covars.shape[-2:]).copy()
    w, v = np.linalg.eigh(mats)
    low = w[:, 0] < min_covar
    if low.any():
        mats[low] = (v[low] * np.maximum(w[low], min_covar)[:, None, :]) @ np.swapaxes(v[low], 1,
                                                                                       2)
    return mats.reshape(covars.shape)


def _weights(means, covars, covariance_type, x0, full_features):
    """Weight columns (n_features_phi, n_states) for one block of states."""
    k, d = means.shape
    mu = means - x0
    if covariance_type in ("spherical", "diag"):
        var = covars if covariance_type == "diag" else np.repeat(covars[:, None], d, 1)
        prec = 1.0 / var
        quad = -0.5 * prec
        if full_features:
            iu = np.triu_indices(d)
            q = np.zeros((k, len(iu[0])))
            q[:, iu[0] == iu[1]] = quad
            quad = q
        lin = mu * prec
        const = -0.5 * (d * _LOG_2PI + np.log(var).sum(1) + (mu * mu * prec).sum(1))
    else:
        cov = covars if covariance_type == "full" else np.broadcast_to(covars, (k, d, d))
        chol = np.linalg.cholesky(cov)
        chol_inv = np.linalg.solve(chol, np.broadcast_to(np.eye(d), (k, d, d)))
        prec = np.swapaxes(chol_inv, 1, 2) @ chol_inv
        iu = np.triu_indices(d)
        quad = np.where(iu[0] == iu[1], -0.5, -1.0) * prec[:, iu[0], iu[1]]
        lin = np.einsum("kij,kj->ki", prec, mu)
        z = np.einsum("kij,kj->ki", chol_inv, mu)
        log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(1)
        const = -0.5 * (d * _LOG_2PI + log_det + (z * z).sum(1))
    return np.vstack([quad.T, lin.T, const[None, :]])


class GaussianTable:
    """Log-densities of a set of Gaussian states as one matmul.

    ``blocks`` is a sequence of ``(means, compact covars, covariance_type)``,
    one per model (or channel); the columns of :meth:`log_prob` are their
    states in order. All blocks share ``n_features``.
    """

    def __init__(self, blocks):
        means = [np.asarray(b[0], dtype=float) for b in blocks]
        d = means[0].shape[1]
        self.n_features = d
        self.full = any(b[2] in ("full", "tied") for b in blocks)
        self.x0 = np.concatenate(means).mean(axis=0)
        self._iu = np.triu_indices(d) if self.full else None
        self._nq = len(self._iu[0]) if self.full else d
        self.n_phi = self._nq + d + 1
        self.weights = np.hstack([_weights(m, c, t, self.x0, self.full)
                                  for m, (_, c, t) in zip(means, blocks)])
        self.n_states = self.weights.shape[1]

    def feature_writer(self, n_rows):
        """(buffer, fill): ``fill(X)`` writes phi(X) of n_rows samples into buffer.

        The buffer and its views are made once, so filling one sample per
        call (the streaming scorer) costs two or three numpy calls.
        """
        d, nq = self.n_features, self._nq
        out = np.empty((n_rows, self.n_phi))
        out[:, -1] = 1.0
        xc, quad = out[:, nq:nq + d], out[:, :nq]
        x0 = self.x0
        if not self.full:
            def fill(X):
                np.subtract(X, x0, out=xc)
                np.multiply(xc, xc, out=quad)
                return out
        else:
            i, j = self._iu

            def fill(X):
                np.subtract(X, x0, out=xc)
                np.multiply(xc[:, i], xc[:, j], out=quad)
                return out
        return out, fill

    def features(self, X):
        """phi(X), shape (n, n_phi)."""
        return self.feature_writer(X.shape[0])[1](X)

    def log_prob(self, X):
        """`log` N(x_t | state s) for every row of X (n, n_features): (n, n_states)."""
        return matmul_serial(self.features(X), self.weights)
