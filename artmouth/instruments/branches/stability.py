"""Stability of a periodic solution by Hill's method, with the kernel's delays kept exact.

A perturbation dQ(t) = e^{s t} sum_k d_k e^{i k w t} (k = -K..K) of the periodic solution obeys the
loop linearised about it: d_k = Y(s + i k w) [S(s + i k w) Uj sum_l C_(k-l) L(s + i l w) d_l
- sum_l D_(k-l) d_l], with Y the resonator, L the jet (leaky integral, taps, direct term), S the
source's difference and B-spline spreading (all the kernel's transfer functions,
:class:`~.harmonic_balance.PeriodicModel`, at z = e^{(s + i k w) T}), C the Fourier coefficients of
the slope of the kernel's ``fast_tanh`` along the orbit (central differences of the compiled function,
divided by b) and D those of the vortex loss's slope 2 P_LOSS |Q(t)|. The Floquet exponents are the s
where the Hill matrix M(s) = I - ... is singular. Because of the delays M depends on s
non-linearly, so its eigenvalues are found by Beyn's contour-integral method (
Gauss-Legendre on each side of a rectangle -10/s <= Re s <= 2 w, |Im s| <= 0.55 w, a little taller
than the strip so that period doubling (Im s = w/2) is inside; the exponents found are folded into
the strip and their copies dropped).
The trivial exponent (s = 0, a shift of the time origin) is found too and set aside; the solution is
stable when no other exponent has Re s > 0.
"""

from __future__ import annotations

import numpy as np

from artmouth.kernels import recorder as K

from .continuation import ContinuationError
from .harmonic_balance import PeriodicModel

GAUSS_POINTS = 40  #: Gauss-Legendre points per side of the contour
PROBES = 24  #: columns of the probing matrix (more than the exponents the contour holds)
TRIVIAL = 1e-3  #: |s| / w below which the exponent nearest 0 is the trivial one (a time shift)
UNSTABLE = 1e-5  #: Re s / w above which an exponent is unstable
LEFT_EDGE_PER_S = -10.0  #: left edge of the contour (1/s): exponents damped faster are not sought
RIGHT_EDGE = 2.0  #: right edge, in units of w
TOP_EDGE = 0.55  #: half height, in units of w (a little more than the strip: period doubling is inside)


def _coefficients(x: np.ndarray, n: int) -> np.ndarray:
    """Complex Fourier coefficients c_m, m = -n..n, of N periodic samples ``x`` (x = sum c_m e^{i m w t})."""
    c = np.fft.fft(x) / len(x)
    m = np.arange(-n, n + 1)
    return c[m % len(x)]


def hill_matrix(pm: PeriodicModel, x: np.ndarray, theta: float, harmonics: int | None = None):
    """``(M, w)``: M(s) the Hill matrix (a function of the complex exponent s, 1/s) of the solution ``x`` at
    ``theta`` on the harmonics -K..K of dQ (K = ``harmonics``, default H), and w (rad/s)."""
    p = pm.p
    w, q = pm.unpack(x)
    uj = pm.jet_velocity(theta)
    kk = pm.H if harmonics is None else int(harmonics)
    k = np.arange(-kk, kk + 1)
    z1 = np.exp(1j * pm.h * w * pm.T)
    eta_c = pm.jet(z1, uj) * q
    zz1 = (pm.to_time(eta_c) - p[K.P_Y0]) * p[K.P_INV_BJ]
    zz0 = (pm.to_time(eta_c / z1) - p[K.P_Y0]) * p[K.P_INV_BJ]  # the previous step's z
    # slopes of the kernel's step (PeriodicModel.spread_terms: fast_tanh, the centroid, _b3) in z1 and z0,
    # by central differences of the compiled functions, per metre of eta
    eps = 1e-6
    up1, dn1 = pm.spread_terms(zz0, zz1 + eps, uj), pm.spread_terms(zz0, zz1 - eps, uj)
    up0, dn0 = pm.spread_terms(zz0 + eps, zz1, uj), pm.spread_terms(zz0 - eps, zz1, uj)
    g1 = [_coefficients((u - d) / (2 * eps) * p[K.P_INV_BJ], 2 * kk) for u, d in zip(up1, dn1, strict=True)]
    g0 = [_coefficients((u - d) / (2 * eps) * p[K.P_INV_BJ], 2 * kk) for u, d in zip(up0, dn0, strict=True)]
    qt = pm.to_time(q)
    d = _coefficients(2.0 * p[K.P_LOSS] * np.abs(qt), 2 * kk)
    idx = k[:, None] - k[None, :] + 2 * kk
    g1m, g0m, dm = [g[idx] for g in g1], [g[idx] for g in g0], d[idx]
    eye = np.eye(len(k))

    def hill(s: complex) -> np.ndarray:
        z = np.exp((s + 1j * k * w) * pm.T)
        lj = pm.jet(z, uj)
        src = sum(z[:, None] ** -j * (g1m[j] * lj[None, :] + g0m[j] * (lj / z)[None, :]) for j in range(4))
        return eye - pm.resonator(z)[:, None] * (src - dm)

    return hill, w


def floquet_exponents(pm: PeriodicModel, x: np.ndarray, theta: float, harmonics: int | None = None,
                      seed: int = 7) -> tuple[np.ndarray, float]:
    """Floquet exponents s (1/s) of the solution ``x`` at ``theta`` in the fundamental strip, and w (rad/s).

    The trivial exponent is included (the one nearest 0).
    """
    hill, w = hill_matrix(pm, x, theta, harmonics)
    n = 2 * (pm.H if harmonics is None else int(harmonics)) + 1
    rng = np.random.default_rng(seed)
    v = rng.standard_normal((n, PROBES)) + 1j * rng.standard_normal((n, PROBES))
    a0 = np.zeros((n, PROBES), dtype=complex)
    a1 = np.zeros((n, PROBES), dtype=complex)
    for s, ds in zip(*contour(w), strict=False):
        sol = np.linalg.solve(hill(s), v) * ds
        a0 += sol
        a1 += s * sol
    a0 /= 2j * np.pi
    a1 /= 2j * np.pi
    try:
        if not (np.all(np.isfinite(a0)) and np.all(np.isfinite(a1))):
            raise np.linalg.LinAlgError("the contour integral is not finite")
        u, sv, wh = _svd(a0)
    except np.linalg.LinAlgError as err:  # an exponent on the contour, or a singular Hill matrix there
        raise ContinuationError(f"Hill's method failed at theta {theta:.4f} (f {w / (2 * np.pi):.2f} Hz): "
                                f"{err}") from None
    r = int(np.sum(sv > sv[0] * 1e-8)) if sv[0] > 0 else 0
    if r == 0:
        return np.zeros(0, dtype=complex), w
    bmat = u[:, :r].conj().T @ a1 @ wh[:r].conj().T / sv[:r]
    vals, vecs = np.linalg.eig(bmat)
    vecs = u[:, :r] @ vecs
    lo, hi, top = LEFT_EDGE_PER_S, RIGHT_EDGE * w, TOP_EDGE * w
    found = []
    for e, x in zip(vals, vecs.T, strict=False):
        if not (lo < e.real < hi and abs(e.imag) < top):
            continue
        e = _refine(hill, e, x, w)  # Beyn's estimates are refined (and spurious ones dropped) by Newton
        if e is not None and lo < e.real < hi:
            found.append(e)
    # the exponents are defined modulo i w: fold into the fundamental strip, drop the copies
    ev = np.array(found, dtype=complex)
    ev = ev.real + 1j * ((ev.imag + 0.5 * w) % w - 0.5 * w)
    keep: list[complex] = []
    for e in sorted(ev, key=lambda e: (e.real, e.imag)):
        di = [abs(e.imag - o.imag) for o in keep]
        if all(abs(e.real - o.real) + min(d, w - d) > 1e-5 * w for o, d in zip(keep, di, strict=False)):
            keep.append(e)
    return np.array(keep, dtype=complex), w


def _svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin SVD by LAPACK's divide and conquer (gesdd), or by gesvd where gesdd does not converge (it can fail on
    finite, ill-conditioned matrices that gesvd handles)."""
    try:
        return np.linalg.svd(a, full_matrices=False)
    except np.linalg.LinAlgError:
        import scipy.linalg

        try:
            return scipy.linalg.svd(a, full_matrices=False, lapack_driver="gesvd")
        except ValueError as e:  # scipy raises LinAlgError (a ValueError) when gesvd fails too
            raise np.linalg.LinAlgError(f"SVD did not converge ({e})") from None


def _refine(hill, s: complex, x: np.ndarray, w: float, iterations: int = 8) -> complex | None:
    """Newton on the non-linear eigenproblem M(s) x = 0, c^H x = 1; None when it does not converge."""
    c = x / np.vdot(x, x)
    n = len(x)
    with np.errstate(all="ignore"):
        return _newton_eig(hill, s, x, c, n, w, iterations)


def _newton_eig(hill, s, x, c, n, w, iterations):
    for _ in range(iterations):
        m = hill(s)
        h = 1e-4 * w
        dm = (hill(s + h) - hill(s - h)) / (2 * h)
        a = np.zeros((n + 1, n + 1), dtype=complex)
        a[:n, :n] = m
        a[:n, n] = dm @ x
        a[n, :n] = c.conj()
        rhs = -np.concatenate([m @ x, [np.vdot(c, x) - 1.0]])
        try:
            d = np.linalg.solve(a, rhs)
        except np.linalg.LinAlgError:  # pragma: no cover
            return None
        x = x + d[:n]
        s = s + d[n]
        if not np.isfinite(s):
            return None
        if abs(d[n]) < 1e-7 * w:
            return s if np.linalg.norm(hill(s) @ x) < 1e-6 * np.linalg.norm(x) else None
    return None


def contour(w: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes s and weights ds (Gauss-Legendre on each side) of the rectangle
    LEFT_EDGE_PER_S <= Re s <= RIGHT_EDGE w, |Im s| <= TOP_EDGE w, counter-clockwise."""
    x, wt = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    lo, hi, top = LEFT_EDGE_PER_S, RIGHT_EDGE * w, TOP_EDGE * w
    corners = [lo - 1j * top, hi - 1j * top, hi + 1j * top, lo + 1j * top, lo - 1j * top]
    nodes, weights = [], []
    for a, b in zip(corners[:-1], corners[1:], strict=False):
        nodes.append(0.5 * (a + b) + 0.5 * (b - a) * x)
        weights.append(0.5 * (b - a) * wt)
    return np.concatenate(nodes), np.concatenate(weights)


def classify(exponents: np.ndarray, w: float) -> tuple[bool, float, np.ndarray]:
    """(stable, largest real part of the non-trivial exponents (1/s), the non-trivial exponents).

    The exponent nearest 0, when within TRIVIAL w of it, is the trivial one; a real part above
    UNSTABLE w counts as unstable.
    """
    if len(exponents) == 0:
        return True, float("-inf"), exponents
    i0 = int(np.argmin(np.abs(exponents)))
    rest = np.delete(exponents, i0) if abs(exponents[i0]) < TRIVIAL * w else exponents
    worst = float(np.max(rest.real)) if len(rest) else float("-inf")
    return bool(worst <= UNSTABLE * w), worst, rest
