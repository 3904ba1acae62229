"""Least-squares fits of damped sinusoids to sampled responses, and response classification.

Bennett & Desmarais (1975), "Curve fitting of aeroelastic transient response data with exponential
functions", NASA SP-415: a transient y(t) is approximated by a sum of exponentially damped sinusoids

    y(t) ~ c + sum_k exp(sigma_k (t - t0)) (a_k cos(omega_k (t - t0)) + b_k sin(omega_k (t - t0))),

whose parameters come from a nonlinear least-squares fit; each term gives a mode's damped frequency
f_k = omega_k / 2 pi and damping ratio zeta_k = -sigma_k / sqrt(sigma_k^2 + omega_k^2) (positive: decaying).

The starting guess is the matrix pencil of Hua & Sarkar (1990) (IEEE Trans. ASSP 38(5) 814-824): the
poles z_k = exp(s_k dt) of a uniformly sampled sum of exponentials are the generalised eigenvalues of two
shifted Hankel blocks, filtered through a truncated SVD of the data. The guess is then refined by
Levenberg-Marquardt (Marquardt 1963) on the full record with the analytic Jacobian. NumPy only.

Also here: the response classification damped / lco / divergent from the trend of the cycle amplitudes,
and the limit-cycle amplitude (half peak-to-peak over the last quarter) and frequency (zero crossings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from corofsi.errors import InputError

__all__ = [
    "CommonPoleFit",
    "DampedMode",
    "DampedSinusoidFit",
    "EnvelopeSaturation",
    "ResponseTrend",
    "SATURATION_WINDOW",
    "classify_response",
    "envelope_saturation",
    "fit_common_poles",
    "fit_damped_sinusoids",
    "lco_amplitude",
    "lco_frequency",
    "matrix_pencil_poles",
    "response_trend",
]


@dataclass(frozen=True)
class DampedMode:
    """One fitted term A exp(sigma (t - t0)) cos(omega (t - t0) + phase)."""

    frequency_hz: float  #: damped frequency omega / 2 pi [Hz]
    damping_ratio: float  #: zeta = -sigma / |s|, positive when the term decays [-]
    amplitude: float  #: A at t0 [units of y]
    phase: float  #: [rad]
    decay_rate: float  #: sigma [1/s]

    @property
    def natural_frequency_hz(self) -> float:
        """|s| / 2 pi [Hz]."""
        return float(np.hypot(self.decay_rate, 2.0 * np.pi * self.frequency_hz) / (2.0 * np.pi))


@dataclass(frozen=True)
class DampedSinusoidFit:
    """Result of :func:`fit_damped_sinusoids`; ``modes`` sorted by decreasing amplitude."""

    modes: tuple[DampedMode, ...]
    offset: float
    t0: float
    r_squared: float  #: 1 - SS_res / SS_tot over the fitted record
    normalized_residual: float  #: ||y - fit|| / ||y - mean(y)||
    iterations: int

    def evaluate(self, t: ArrayLike) -> NDArray[np.float64]:
        """The fitted curve at times ``t``."""
        tau = np.asarray(t, dtype=np.float64) - self.t0
        y = np.full_like(tau, self.offset)
        for m in self.modes:
            y += m.amplitude * np.exp(m.decay_rate * tau) * np.cos(2 * np.pi * m.frequency_hz * tau + m.phase)
        return y


def _check_signal(t: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    tt = np.asarray(t, dtype=np.float64).ravel()
    yy = np.asarray(y, dtype=np.float64).ravel()
    if tt.shape != yy.shape:
        raise InputError(f"time and signal must have the same length, got {tt.shape} and {yy.shape}")
    if tt.size < 8:
        raise InputError(f"need at least 8 samples to fit damped sinusoids, got {tt.size}")
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(yy))):
        raise InputError("time or signal contains non-finite values")
    d = np.diff(tt)
    dt = float(np.mean(d))
    if dt <= 0 or np.max(np.abs(d - dt)) > 1e-6 * dt + 1e-12:
        raise InputError("the samples must be uniformly spaced in time, increasing")
    return tt, yy, dt


def matrix_pencil_poles(y: ArrayLike, dt: float, order: int, *, pencil: int | None = None) -> NDArray:
    """Continuous-time poles s_k (complex, 1/s) of ``order`` exponentials in uniformly sampled ``y``.

    Hua & Sarkar (1990): Hankel matrix Y (N - L) x (L + 1), SVD truncated to ``order`` right singular
    vectors V; poles z = eig(pinv(V[:-1]) V[1:]), s = ln z / dt. ``pencil`` L defaults to N // 3.
    ``y`` (N,) or (N, C): several channels sharing their poles stack their Hankel blocks (the
    multi-channel pencil), so the poles are those of the whole set of signals.
    """
    yy = np.asarray(y, dtype=np.float64)
    if yy.ndim == 1:
        yy = yy[:, None]
    n = yy.shape[0]
    ell = pencil if pencil is not None else max(order + 1, n // 3)
    ell = min(ell, n - order - 1)
    if ell < order or order < 1:
        raise InputError(f"matrix pencil: record of {n} samples too short for order {order}")
    rows = n - ell
    idx = np.arange(rows)[:, None] + np.arange(ell + 1)[None, :]
    hankel = np.vstack([yy[idx, c] for c in range(yy.shape[1])])
    _, _, vh = np.linalg.svd(hankel, full_matrices=False)
    v = vh[:order].T  # (L+1, order)
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    z = z[np.abs(z) > 1e-300]
    return np.log(z.astype(complex)) / dt


def _design(tau: NDArray, sig: NDArray, om: NDArray, offset: bool) -> NDArray:
    """Basis columns [e cos, e sin] per term (interleaved), plus a column of ones with ``offset``."""
    e = np.exp(np.outer(tau, sig))
    k = sig.size
    basis = np.empty((tau.size, 2 * k + (1 if offset else 0)))
    basis[:, 0 : 2 * k : 2] = e * np.cos(np.outer(tau, om))
    basis[:, 1 : 2 * k : 2] = e * np.sin(np.outer(tau, om))
    if offset:
        basis[:, -1] = 1.0
    return basis


def _residual_and_jacobian(
    tau: NDArray, y: NDArray, theta: NDArray, k: int, offset: bool
) -> tuple[NDArray, NDArray]:
    """Residual r = y - model (C N,) and d model / d theta for the common-pole model.

    theta = [sigma_1..K, omega_1..K, then per channel (a_1, b_1, ..., a_K, b_K, (c))]; y is (N, C).
    """
    n, nch = y.shape
    p = 2 * k + (1 if offset else 0)
    sig, om = theta[:k], theta[k : 2 * k]
    lin = theta[2 * k :].reshape(nch, p)
    basis = _design(tau, sig, om, offset)  # (N, P)
    ec, es = basis[:, 0 : 2 * k : 2], basis[:, 1 : 2 * k : 2]
    model = basis @ lin.T  # (N, C)
    jac = np.zeros((nch * n, theta.size))
    tcol = tau[:, None]
    for c in range(nch):
        a, b = lin[c, 0 : 2 * k : 2], lin[c, 1 : 2 * k : 2]
        rows = slice(c * n, (c + 1) * n)
        jac[rows, :k] = tcol * (ec * a + es * b)
        jac[rows, k : 2 * k] = tcol * (-es * a + ec * b)
        jac[rows, 2 * k + c * p : 2 * k + (c + 1) * p] = basis
    return (y - model).T.ravel(), jac


def _levenberg_marquardt(
    tau: NDArray, y: NDArray, theta0: NDArray, k: int, offset: bool, max_iterations: int
) -> tuple[NDArray, int]:
    """Marquardt (1963) with diagonal scaling; stops when the cost no longer decreases."""
    theta = theta0.copy()
    r, jac = _residual_and_jacobian(tau, y, theta, k, offset)
    cost = float(r @ r)
    lam = 1e-3
    it = 0
    while it < max_iterations:
        it += 1
        jtj = jac.T @ jac
        g = jac.T @ r
        diag = np.diag(jtj).copy()
        diag[diag <= 0] = 1.0
        improved = False
        rel = 0.0
        step = np.zeros_like(theta)
        for _ in range(30):
            try:
                step = np.linalg.solve(jtj + lam * np.diag(diag), g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            trial = theta + step
            with np.errstate(over="ignore", invalid="ignore"):
                r_t, j_t = _residual_and_jacobian(tau, y, trial, k, offset)
                c_t = float(r_t @ r_t)
            if np.isfinite(c_t) and c_t < cost:
                rel = (cost - c_t) / max(cost, 1e-300)
                theta, jac, r, cost = trial, j_t, r_t, c_t
                lam = max(lam / 10.0, 1e-12)
                improved = True
                break
            lam *= 10.0
        if not improved or rel < 1e-14:
            break
        if np.max(np.abs(step) / (np.abs(theta) + 1e-12)) < 1e-12:
            break
    return theta, it


@dataclass(frozen=True)
class CommonPoleFit:
    """Damped sinusoids with poles shared by several channels (:func:`fit_common_poles`).

    Terms are sorted by decreasing total contribution; ``amplitudes``/``phases`` are (C, K), each
    channel's term A exp(sigma (t - t0)) cos(omega (t - t0) + phase).
    """

    frequencies_hz: NDArray[np.float64]  #: (K,) damped frequencies [Hz]
    damping_ratios: NDArray[np.float64]  #: (K,) zeta, positive when decaying
    decay_rates: NDArray[np.float64]  #: (K,) sigma [1/s]
    amplitudes: NDArray[np.float64]  #: (C, K) [units of the channel]
    phases: NDArray[np.float64]  #: (C, K) [rad]
    offsets: NDArray[np.float64]  #: (C,)
    contributions: NDArray[np.float64]  #: (C, K) RMS of each term over the record
    r_squared: NDArray[np.float64]  #: (C,)
    normalized_residual: NDArray[np.float64]  #: (C,) ||y - fit|| / ||y - mean y||
    t0: float
    iterations: int

    def evaluate(self, t: ArrayLike) -> NDArray[np.float64]:
        """The fitted channels at times ``t``: (n_t, C)."""
        tau = np.asarray(t, dtype=np.float64) - self.t0
        om = 2 * np.pi * self.frequencies_hz
        e = np.exp(np.outer(tau, self.decay_rates))
        out = np.tile(self.offsets, (tau.size, 1))
        for c in range(self.offsets.size):
            out[:, c] += np.sum(self.amplitudes[c] * e * np.cos(np.outer(tau, om) + self.phases[c]), axis=1)
        return out

    def channel_modes(self, channel: int) -> tuple[DampedMode, ...]:
        """The terms as seen in one channel, largest contribution first."""
        order = np.argsort(-self.contributions[channel])
        return tuple(
            DampedMode(
                frequency_hz=float(self.frequencies_hz[j]),
                damping_ratio=float(self.damping_ratios[j]),
                amplitude=float(self.amplitudes[channel, j]),
                phase=float(self.phases[channel, j]),
                decay_rate=float(self.decay_rates[j]),
            )
            for j in order
        )

    def dominant(self, channel: int) -> int:
        """Index of the term contributing most to ``channel``."""
        return int(np.argmax(self.contributions[channel]))


def _rms_growth(sig: NDArray, span: float) -> NDArray:
    """sqrt(mean over [0, span] of exp(2 sigma t)) for each sigma."""
    x = 2.0 * sig * span
    with np.errstate(over="ignore"):
        g = np.where(np.abs(x) < 1e-8, 1.0 + 0.5 * x, np.expm1(x) / np.where(x == 0, 1.0, x))
    return np.sqrt(np.abs(g))


def fit_common_poles(
    t: ArrayLike,
    y: ArrayLike,
    n_poles: int = 1,
    *,
    offset: bool = True,
    extra_terms: int = 2,
    max_samples: int = 400,
    max_iterations: int = 200,
    frequency_range_hz: tuple[float, float] | None = None,
) -> CommonPoleFit:
    """Fit damped sinusoids with poles common to every column of ``y`` (N,) or (N, C).

    Bennett & Desmarais (1975) least squares, started from the (multi-channel) matrix pencil of Hua &
    Sarkar (1990) and refined by Levenberg-Marquardt on every sample.

    Parameters
    ----------
    t, y
        Uniformly spaced times [s] and the sampled responses (e.g. the modal coordinates, one per column).
    n_poles
        Number of terms reported (the largest by RMS contribution over the record, channels normalised).
    offset
        Fit a constant per channel (a static deformation about which the structure vibrates).
    extra_terms
        Up to this many further terms found by the pencil are kept in the fit when their contribution
        exceeds 5 % of the largest, so that a weak neighbouring mode does not bias the reported ones.
    max_samples
        The pencil works on the record decimated to about this many samples (its SVD costs O(N^3));
        the least-squares refinement always uses every sample.
    frequency_range_hz
        Only poles with damped frequency in this band are kept [Hz]; default (0, 0.9 Nyquist of the
        decimated record).
    """
    yy = np.asarray(y, dtype=np.float64)
    if yy.ndim == 1:
        yy = yy[:, None]
    if yy.ndim != 2:
        raise InputError(f"signals: expected (N,) or (N, C), got shape {yy.shape}")
    tt, _, dt = _check_signal(t, yy[:, 0])
    if yy.shape[0] != tt.size or not np.all(np.isfinite(yy)):
        raise InputError(f"signals: expected {tt.size} finite rows, got shape {yy.shape}")
    if n_poles < 1:
        raise InputError(f"n_poles must be >= 1, got {n_poles}")
    nch = yy.shape[1]
    t0 = float(tt[0])
    tau = tt - t0
    span = float(tau[-1]) if tau[-1] > 0 else 1.0
    scale = np.std(yy, axis=0)
    for c in range(nch):
        if scale[c] == 0.0:
            scale[c] = max(float(np.max(np.abs(yy[:, c]))), 1.0)
    ys = yy / scale
    mean = np.mean(ys, axis=0)

    stride = max(1, int(np.ceil(tt.size / max_samples)))
    yd = ys[::stride] - (mean if offset else 0.0)
    dtd = dt * stride
    f_lo, f_hi = frequency_range_hz if frequency_range_hz is not None else (0.0, 0.9 * 0.5 / dtd)
    n_terms = n_poles + max(0, extra_terms)
    order = min(2 * n_terms + (1 if offset else 0), yd.shape[0] // 3)
    poles = matrix_pencil_poles(yd, dtd, max(order, 2))
    fr = poles.imag / (2 * np.pi)
    poles = poles[(fr > max(f_lo, 1e-9 / span)) & (fr < f_hi)]
    if poles.size == 0:  # no oscillatory pole: start from the spectrum's peak
        spec = np.sum(np.abs(np.fft.rfft(yd * np.hanning(yd.shape[0])[:, None], axis=0)), axis=1)
        freqs = np.fft.rfftfreq(yd.shape[0], dtd)
        poles = np.array([1j * 2 * np.pi * freqs[int(np.argmax(spec[1:]) + 1)]])
    # Contributions of the candidates by linear least squares on the decimated record.
    taud = np.arange(yd.shape[0]) * dtd
    coef, *_ = np.linalg.lstsq(_design(taud, poles.real, poles.imag, offset), ys[::stride], rcond=None)
    amps = np.hypot(coef[0 : 2 * poles.size : 2], coef[1 : 2 * poles.size : 2])  # (K, C)
    contrib = np.sum(amps * _rms_growth(poles.real, span)[:, None], axis=1)
    ranked = np.argsort(-contrib)
    chosen = list(ranked[:n_poles])
    for j in ranked[n_poles:]:
        if len(chosen) >= n_terms:
            break
        if contrib[j] >= 0.05 * contrib[ranked[0]]:
            chosen.append(j)
    k = len(chosen)
    sel = poles[chosen]
    # Refine on the whole record, time scaled to [0, 1] for conditioning.
    ts = tau / span
    sig0, om0 = sel.real * span, sel.imag * span
    lin, *_ = np.linalg.lstsq(_design(ts, sig0, om0, offset), ys, rcond=None)  # (P, C)
    theta0 = np.concatenate([sig0, om0, lin.T.ravel()])
    theta, iterations = _levenberg_marquardt(ts, ys, theta0, k, offset, max_iterations)
    r, _ = _residual_and_jacobian(ts, ys, theta, k, offset)
    res = r.reshape(nch, -1)
    dev = ys - ys.mean(axis=0)
    ss_res = np.sum(res**2, axis=1)
    ss_tot = np.sum(dev**2, axis=0)
    safe = np.where(ss_tot > 0, ss_tot, 1.0)
    r2 = np.where(ss_tot > 0, 1.0 - ss_res / safe, np.where(ss_res == 0, 1.0, 0.0))
    nres = np.where(ss_tot > 0, np.sqrt(ss_res / safe), 0.0)
    p = 2 * k + (1 if offset else 0)
    sig = theta[:k] / span
    om = theta[k : 2 * k] / span
    lin_f = theta[2 * k :].reshape(nch, p)
    a = lin_f[:, 0 : 2 * k : 2] * scale[:, None]
    b = lin_f[:, 1 : 2 * k : 2] * scale[:, None]
    flip = om < 0  # cos(-wt) = cos(wt), sin(-wt) = -sin(wt)
    om = np.abs(om)
    b = np.where(flip[None, :], -b, b)
    amp = np.hypot(a, b)
    phase = np.arctan2(-b, a)
    contrib_f = amp * _rms_growth(sig, span)[None, :]
    order_k = np.argsort(-np.sum(contrib_f / scale[:, None], axis=0))[:n_poles]
    mag = np.hypot(sig, om)
    zeta = np.where(mag > 0, -sig / np.where(mag > 0, mag, 1.0), 0.0)
    return CommonPoleFit(
        frequencies_hz=om[order_k] / (2 * np.pi),
        damping_ratios=zeta[order_k],
        decay_rates=sig[order_k],
        amplitudes=amp[:, order_k],
        phases=phase[:, order_k],
        offsets=(lin_f[:, -1] * scale) if offset else np.zeros(nch),
        contributions=contrib_f[:, order_k],
        r_squared=r2,
        normalized_residual=nres,
        t0=t0,
        iterations=iterations,
    )


def fit_damped_sinusoids(
    t: ArrayLike,
    y: ArrayLike,
    n_modes: int = 1,
    *,
    offset: bool = True,
    extra_terms: int = 2,
    max_samples: int = 400,
    max_iterations: int = 200,
    frequency_range_hz: tuple[float, float] | None = None,
) -> DampedSinusoidFit:
    """Fit ``n_modes`` exponentially damped sinusoids (plus a constant) to one uniformly sampled record.

    The single-channel case of :func:`fit_common_poles` (same parameters); ``modes`` are sorted by
    decreasing amplitude at ``t[0]``.
    """
    yy = np.asarray(y, dtype=np.float64).ravel()
    tt = np.asarray(t, dtype=np.float64).ravel()
    if tt.shape != yy.shape:
        raise InputError(f"time and signal must have the same length, got {tt.shape} and {yy.shape}")
    fit = fit_common_poles(
        tt,
        yy,
        n_modes,
        offset=offset,
        extra_terms=extra_terms,
        max_samples=max_samples,
        max_iterations=max_iterations,
        frequency_range_hz=frequency_range_hz,
    )
    modes = sorted(fit.channel_modes(0), key=lambda m: -m.amplitude)
    return DampedSinusoidFit(
        modes=tuple(modes),
        offset=float(fit.offsets[0]),
        t0=fit.t0,
        r_squared=float(fit.r_squared[0]),
        normalized_residual=float(fit.normalized_residual[0]),
        iterations=fit.iterations,
    )


# --------------------------------------------------------------------------------------------------
# Response classification and limit cycles


@dataclass(frozen=True)
class ResponseTrend:
    """Trend of the cycle amplitudes of a response over its analysed window."""

    growth_rate: float  #: d ln(amplitude) / dt over the window [1/s]
    frequency_hz: float  #: mean frequency of the cycles in the window [Hz]
    equivalent_damping: float  #: -growth_rate / (2 pi f): positive decays, negative grows [-]
    final_amplitude: float  #: half peak-to-peak of the last cycle
    peak_amplitude: float  #: largest half peak-to-peak over the whole record
    cycles: int  #: cycles in the window


def _upward_crossings(y: NDArray, level: float, hysteresis: float = 0.2) -> NDArray[np.int64]:
    """Indices i where y crosses ``level`` upwards between samples i-1 and i, counting a crossing only
    after y has been below ``level - band`` since the previous one (a Schmitt trigger, band =
    ``hysteresis`` x half the range of y): the higher harmonics of a nonlinear oscillation then add no
    spurious cycles."""
    s = np.asarray(y, dtype=np.float64) - level
    band = hysteresis * 0.5 * float(np.max(s) - np.min(s)) if s.size else 0.0
    out = []
    armed = False
    for i in range(1, s.size):
        if s[i] < -band:
            armed = True
        if armed and s[i - 1] < 0 <= s[i]:
            out.append(i)
            armed = False
    return np.asarray(out, dtype=np.int64)


def _cycles(t: NDArray, y: NDArray, level: float) -> list[tuple[int, int]]:
    """Index ranges [i0, i1) between consecutive upward crossings of ``level`` (with hysteresis)."""
    up = _upward_crossings(y, level)
    return [(int(a), int(b)) for a, b in zip(up[:-1], up[1:], strict=False)]


def _cycle_amplitudes(t: NDArray, y: NDArray, cycles: list[tuple[int, int]]) -> tuple[NDArray, NDArray]:
    """Mid-time and half peak-to-peak of each cycle ``[i0, i1)``."""
    tc = np.array([0.5 * (t[a] + t[b - 1]) for a, b in cycles])
    amp = np.array([0.5 * (np.max(y[a:b]) - np.min(y[a:b])) for a, b in cycles])
    return tc, amp


def response_trend(t: ArrayLike, y: ArrayLike, *, window: float = 0.5) -> ResponseTrend:
    """Exponential trend of the cycle amplitudes over the last ``window`` fraction of the record.

    Cycles run between upward crossings of the window's mean; each cycle's amplitude is its half
    peak-to-peak. ln(amplitude) is fitted by a straight line in time (least squares).
    """
    tt = np.asarray(t, dtype=np.float64).ravel()
    yy = np.asarray(y, dtype=np.float64).ravel()
    if tt.size != yy.size or tt.size < 4:
        raise InputError("response_trend: time and signal must have the same length (>= 4)")
    t_start = tt[0] + (1.0 - window) * (tt[-1] - tt[0])
    sel = tt >= t_start
    tw, yw = tt[sel], yy[sel]
    cyc = _cycles(tw, yw, float(np.mean(yw)))
    peak_all = 0.5 * float(np.max(yy) - np.min(yy))
    if len(cyc) < 2:
        half = 0.5 * float(np.max(yw) - np.min(yw)) if yw.size else 0.0
        return ResponseTrend(0.0, 0.0, 0.0, half, peak_all, len(cyc))
    tc, amp = _cycle_amplitudes(tw, yw, cyc)
    period = float(np.mean([tw[b] - tw[a] for a, b in cyc]))
    freq = 1.0 / period if period > 0 else 0.0
    good = amp > 0
    if np.count_nonzero(good) >= 2:
        slope = float(np.polyfit(tc[good], np.log(amp[good]), 1)[0])
    else:
        slope = 0.0
    eq = -slope / (2 * np.pi * freq) if freq > 0 else 0.0
    return ResponseTrend(slope, freq, eq, float(amp[-1]), peak_all, len(cyc))


#: A response below this times its record's peak has died out (:func:`classify_response`: damped).
NEGLIGIBLE_AMPLITUDE = 1e-3

#: Fraction of the record (at the end) over which :func:`classify_response` fits the envelope's
#: saturation: longer than the trend's window, since the fit needs 5 cycles or more.
SATURATION_WINDOW = 0.75


@dataclass(frozen=True)
class EnvelopeSaturation:
    """Stuart-Landau fit of a response's cycle amplitudes: ``d ln A/dt = sigma0 - kappa A**2``.

    The amplitude equation of an oscillation near a supercritical Hopf bifurcation (Stuart 1960; the
    normal form of the onset of a limit cycle): a linear system has ``kappa = 0`` (constant growth or
    decay), a hardening nonlinearity ``kappa > 0``, and with ``sigma0 > 0`` the envelope settles at
    ``A_sat = sqrt(sigma0 / kappa)`` from below (growth slowing) or from above (decay slowing).
    """

    sigma0: float  #: growth rate at vanishing amplitude [1/s]
    kappa: float  #: decrease of the growth rate per unit squared amplitude [1/(s m^2)]
    rate_first: float  #: fitted d ln A/dt at the window's first cycle [1/s]
    rate_last: float  #: fitted d ln A/dt at its last cycle [1/s]
    r_squared: float  #: of the straight-line fit of the cycle-to-cycle rates against A**2
    cycles: int  #: cycles in the window

    @property
    def saturation_amplitude(self) -> float:
        """``sqrt(sigma0 / kappa)`` when both are positive, else NaN (no limit cycle predicted)."""
        if self.sigma0 > 0.0 and self.kappa > 0.0:
            return float(np.sqrt(self.sigma0 / self.kappa))
        return math.nan

    def is_settling(self, *, slowdown: float = 0.5, min_r_squared: float = 0.6) -> bool:
        """True when the envelope is settling on a limit cycle: a positive small-amplitude growth, a
        hardening ``kappa``, the rate at the last cycle at most ``slowdown`` times the rate at the first
        (same sign: the trend is running out) and the straight line explaining the rates (R**2)."""
        return (
            self.sigma0 > 0.0
            and self.kappa > 0.0
            and self.r_squared >= min_r_squared
            and self.rate_first * self.rate_last >= 0.0
            and abs(self.rate_last) <= slowdown * abs(self.rate_first)
        )


def envelope_saturation(t: ArrayLike, y: ArrayLike, *, window: float = 0.5) -> EnvelopeSaturation | None:
    """Least-squares Stuart-Landau fit (:class:`EnvelopeSaturation`) of the cycle amplitudes over the last
    ``window`` fraction of the record; ``None`` with fewer than 5 cycles there.

    Each pair of consecutive cycles gives a rate ``ln(A_i+1 / A_i) / (t_i+1 - t_i)`` at the squared
    amplitude ``A_i A_i+1``; the rates are fitted by a straight line in the squared amplitude.
    """
    tt = np.asarray(t, dtype=np.float64).ravel()
    yy = np.asarray(y, dtype=np.float64).ravel()
    if tt.size != yy.size or tt.size < 4:
        raise InputError("envelope_saturation: time and signal must have the same length (>= 4)")
    sel = tt >= tt[0] + (1.0 - window) * (tt[-1] - tt[0])
    tw, yw = tt[sel], yy[sel]
    cyc = _cycles(tw, yw, float(np.mean(yw)))
    if len(cyc) < 5:
        return None
    tc, amp = _cycle_amplitudes(tw, yw, cyc)
    if np.any(amp <= 0.0):
        return None
    rate = np.log(amp[1:] / amp[:-1]) / np.diff(tc)
    a2 = amp[1:] * amp[:-1]
    slope, intercept = np.polyfit(a2, rate, 1)
    fitted = intercept + slope * a2
    ss_res = float(np.sum((rate - fitted) ** 2))
    ss_tot = float(np.sum((rate - np.mean(rate)) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0.0 else 0.0
    return EnvelopeSaturation(
        sigma0=float(intercept),
        kappa=float(-slope),
        rate_first=float(fitted[0]),
        rate_last=float(fitted[-1]),
        r_squared=r2,
        cycles=len(cyc),
    )


def classify_response(
    t: ArrayLike,
    y: ArrayLike,
    *,
    tolerance: float = 0.003,
    window: float = 0.5,
    negligible: float = NEGLIGIBLE_AMPLITUDE,
    stopped_divergent: bool = False,
    linear: bool = False,
) -> str:
    """``"damped"``, ``"lco"`` or ``"divergent"`` from the cycle-amplitude trend (:func:`response_trend`).

    The equivalent damping of the envelope over the last ``window`` of the record decides:
    > ``tolerance`` decays (damped), < -``tolerance`` grows (divergent), otherwise a sustained oscillation
    (lco) — unless its amplitude has fallen below ``negligible`` times the record's peak (damped). A
    growing or decaying envelope that is settling on a limit cycle (:meth:`EnvelopeSaturation.is_settling`:
    a nonlinear plate approaching its cycle from below or above, its rate of growth running out) is an
    lco (that fit runs over the last ``max(window, SATURATION_WINDOW)`` of the record); a ``linear``
    system has no limit cycle to settle on, so for it the trend alone decides (an early transient, e.g.
    a heavily damped branch dying out under a growing one, would otherwise read as settling). A run
    stopped by the divergence guard is divergent whatever its record looks like.
    """
    if stopped_divergent:
        return "divergent"
    tr = response_trend(t, y, window=window)
    if tr.peak_amplitude == 0.0 or tr.final_amplitude <= negligible * tr.peak_amplitude:
        return "damped"
    if tr.cycles < 2:
        return "damped" if tr.final_amplitude < 0.5 * tr.peak_amplitude else "lco"
    if abs(tr.equivalent_damping) <= tolerance:
        return "lco"
    if not linear:
        sat = envelope_saturation(t, y, window=max(window, SATURATION_WINDOW))
        if sat is not None and sat.is_settling():
            return "lco"
    return "damped" if tr.equivalent_damping > 0.0 else "divergent"


def lco_amplitude(t: ArrayLike, y: ArrayLike, *, fraction: float = 0.25) -> float:
    """Half peak-to-peak of ``y`` over the last ``fraction`` of the record (CASES.md ``lco_amplitude``)."""
    tt = np.asarray(t, dtype=np.float64).ravel()
    yy = np.asarray(y, dtype=np.float64).ravel()
    if tt.size == 0:
        return 0.0
    sel = tt >= tt[0] + (1.0 - fraction) * (tt[-1] - tt[0])
    return 0.5 * float(np.max(yy[sel]) - np.min(yy[sel]))


def lco_frequency(t: ArrayLike, y: ArrayLike, *, fraction: float = 0.25) -> float:
    """Mean frequency [Hz] from interpolated upward mean-crossings (with hysteresis) over the last
    ``fraction``; 0 if fewer than two."""
    tt = np.asarray(t, dtype=np.float64).ravel()
    yy = np.asarray(y, dtype=np.float64).ravel()
    sel = tt >= tt[0] + (1.0 - fraction) * (tt[-1] - tt[0])
    tw, yw = tt[sel], yy[sel]
    if tw.size < 4:
        return 0.0
    s = yw - np.mean(yw)
    i = _upward_crossings(yw, float(np.mean(yw))) - 1  # crossing between samples i and i + 1
    if i.size < 2:
        return 0.0
    tc = tw[i] - s[i] * (tw[i + 1] - tw[i]) / (s[i + 1] - s[i])
    return float((i.size - 1) / (tc[-1] - tc[0]))
