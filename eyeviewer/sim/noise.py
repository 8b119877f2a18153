"""The 1/f^alpha ("pink") noise filter P(alpha, f0) and a streaming noise process.

Filter design (MODEL.md section 3; Smith & Smith, "Spectral tilt filters"): four
analog real pole/zero pairs, poles ``wp_k = 2 pi f_lo r^k``, zeros
``wz_k = wp_k r^(alpha/2)``, ``k = 0..3``, ``r = (f_hi/f_lo)^(1/4)``.  Each pair is a
shelf that drops the power by ``r^alpha``, so the cascade approximates
``|H(f)|^2 ~ f^-alpha`` between ``f_lo`` and ``f_hi`` and is flat outside.  The pole
and zero frequencies are pre-warped, mapped with ``bilinear_zpk`` to the noise
rate, and the gain is normalised so that ``|H(e^{j 2 pi f0 / fs})| = 1`` exactly
(unity gain at f0 in the digital domain).  ``alpha = 0`` gives ``H = 1`` (white).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.signal as ss
from numpy.typing import NDArray

ORDER = 4


def tilt_filter_sos(alpha: float, f0_hz: float, fs_hz: float, f_lo_hz: float,
                    f_hi_hz: float) -> NDArray[np.float64]:
    """Second-order sections of the 4th-order 1/f^alpha filter at rate ``fs_hz``.

    Returns an array ``(2, 6)`` for :func:`scipy.signal.sosfilt`.
    """
    if not 0 < f_lo_hz < f_hi_hz < fs_hz / 2:
        raise ValueError(f"need 0 < f_lo ({f_lo_hz:g}) < f_hi ({f_hi_hz:g}) < fs/2 ({fs_hz / 2:g})")
    r = (f_hi_hz / f_lo_hz) ** (1.0 / ORDER)
    fp = f_lo_hz * r ** np.arange(ORDER)
    fz = fp * r ** (alpha / 2.0)
    # Zeros above fs/2 (possible only for alpha near 2 with f_hi near 0.45 fs) are
    # clamped just below Nyquist; their effect there is negligible.
    fz = np.minimum(fz, 0.499 * fs_hz)

    def warp(f: NDArray[np.float64]) -> NDArray[np.float64]:
        return 2.0 * fs_hz * np.tan(np.pi * f / fs_hz)

    z, p, k = ss.bilinear_zpk(-warp(fz), -warp(fp), 1.0, fs_hz)
    sos: NDArray[np.float64] = ss.zpk2sos(z, p, k)
    _, h = ss.sosfreqz(sos, worN=[f0_hz], fs=fs_hz)
    sos[0, :3] /= abs(h[0])
    return sos


def steady_state_zi(sos: NDArray[np.float64], white: NDArray[np.float64]) -> NDArray[np.float64]:
    """Filter state after running ``sos`` over ``white`` from rest."""
    zi = np.zeros((sos.shape[0], 2))
    if white.size:
        _, zi = ss.sosfilt(sos, white, zi=zi)
    return zi


class NoiseProcess:
    """Filtered Gaussian noise on a fixed grid ``t_n = n / fs``, generated on demand.

    The white input is unit-variance (callers scale by sigma), drawn from its own
    ``numpy.random.Generator`` in grid order, so the values at each grid index are
    the same however the grid is extended (one call or many).  The process is a
    discrete-time one: at a time between grid points it holds the value of the
    last grid point (zero-order hold), so its variance does not depend on where
    samples fall between grid points.

    The filter starts in its stationary state: before grid index 0 it runs over
    ``settle`` white values from the same stream (five time constants of the
    slowest pole are enough), so short runs do not begin with a start-up
    transient.  The filter may be replaced while running (:meth:`set_filter`):
    the new filter's state is warmed up on the last ``settle`` white values.

    Parameters
    ----------
    sos : (n_sections, 6) float64 array, or None for white noise.
    fs_hz : grid rate in Hz.
    rng : the stream's own generator.
    settle : white values for the warm-up (and the history kept for set_filter).
    """

    _TRIM_AT = 1 << 19   # trim when this many values are held (keeps copies small)
    _BLOCK = 1 << 13     # fewest values generated at a time

    def __init__(self, sos: NDArray[np.float64] | None, fs_hz: float,
                 rng: np.random.Generator, settle: int = 100_000) -> None:
        self.fs_hz = float(fs_hz)
        self._rng = rng
        self._sos = sos
        self._history = max(int(settle), 1)
        self._zi = None
        if sos is not None:
            self._zi = steady_state_zi(sos, rng.standard_normal(int(settle)))
        self._base = 0                      # grid index of buffer element 0
        self._len = 0                       # valid elements in the buffers
        self._y = np.zeros(4096)            # filtered values (capacity-doubling buffer)
        self._w = np.zeros(4096)            # white input values

    @property
    def n(self) -> int:
        """Number of grid values generated so far."""
        return self._base + self._len

    @property
    def first_index(self) -> int:
        """Grid index of the oldest value still held (older ones were trimmed)."""
        return self._base

    @property
    def held(self) -> int:
        """Number of grid values held in memory."""
        return self._len

    def white(self, start: int, stop: int) -> NDArray[np.float64]:
        """A copy of the white input at grid indices ``[start, stop)`` (values still held)."""
        if not self._base <= start <= stop <= self.n:
            raise IndexError(f"grid indices [{start}, {stop}) are not held; held: "
                             f"[{self._base}, {self.n})")
        held: NDArray[np.float64] = self._w[start - self._base:stop - self._base].copy()
        return held

    def set_filter(self, sos: NDArray[np.float64] | None, from_ns: int | None = None) -> None:
        """Use ``sos`` for the grid values after time ``from_ns`` (default: those not
        generated yet).  Values generated ahead of ``from_ns`` are filtered again from
        the same white noise (the stream's draws do not change); the new filter's
        state is warmed up on the ``settle`` white values before."""
        self._sos = sos
        start = self._len
        if from_ns is not None:
            i = int(self.grid_index(np.array([from_ns]), self.fs_hz)[0]) + 1 - self._base
            start = min(max(i, 0), self._len)
        if sos is None:
            self._zi = None
            self._y[start:self._len] = self._w[start:self._len]
            return
        lo = max(0, start - self._history)
        zi = steady_state_zi(sos, self._w[lo:start])
        if start < self._len:
            y, zi = ss.sosfilt(sos, self._w[start:self._len], zi=zi)
            self._y[start:self._len] = y
        self._zi = zi

    def _ensure(self, n: int) -> None:
        """Generate grid values up to index ``n`` (exclusive)."""
        k = n - self.n
        if k <= 0:
            return
        # generate ahead in blocks: the values do not depend on the block sizes, and
        # the timeline's one-value look-ups (drift at an event) stay cheap
        k = max(k, self._BLOCK)
        need = self._len + k
        if need > self._y.size:
            cap = max(need, 2 * self._y.size)
            self._y = np.concatenate([self._y[:self._len], np.empty(cap - self._len)])
            self._w = np.concatenate([self._w[:self._len], np.empty(cap - self._len)])
        w = self._rng.standard_normal(k)
        if self._sos is None:
            y = w
        else:
            y, self._zi = ss.sosfilt(self._sos, w, zi=self._zi)
        self._y[self._len:need] = y
        self._w[self._len:need] = w
        self._len = need

    def trim(self, t_ns: int) -> None:
        """Forget grid values before time ``t_ns`` (int ns; streaming memory bound).

        Nothing before ``t_ns`` may be asked for afterwards; the last ``settle``
        white values are always kept for :meth:`set_filter`.
        """
        if self._len < self._TRIM_AT:
            return
        keep_from = int(self.grid_index(np.array([t_ns]), self.fs_hz)[0])
        drop = min(keep_from - self._base, self._len - self._history)
        # only when at least half the buffer goes: each value is then moved O(1) times
        # on average (the timeline may have generated far ahead of the samples)
        if drop > 0 and 2 * drop >= self._len:
            keep = self._len - drop
            self._y[:keep] = self._y[drop:self._len]
            self._w[:keep] = self._w[drop:self._len]
            self._len = keep
            self._base += drop

    def grid(self, n: int) -> NDArray[np.float64]:
        """The first ``n`` grid values (only valid before any trim)."""
        self._ensure(n)
        if self._base:
            raise RuntimeError("grid values were trimmed")
        values: NDArray[np.float64] = self._y[:n].copy()
        return values

    @staticmethod
    def grid_index(t_ns: NDArray[np.int64], fs_hz: float) -> NDArray[np.int64]:
        """Index of the grid step holding each time ``t_ns`` (int64 ns, >= 0)."""
        rate = int(round(fs_hz))
        if rate == fs_hz:                       # exact integer arithmetic
            return (np.asarray(t_ns, dtype=np.int64) * rate) // 1_000_000_000
        return (np.asarray(t_ns, dtype=np.int64) * (fs_hz * 1e-9)).astype(np.int64)

    def at_index(self, idx: NDArray[np.int64]) -> NDArray[np.float64]:
        """Values at grid indices ``idx`` (non-decreasing, from :meth:`grid_index`)."""
        if idx.size == 0:
            return np.zeros(idx.shape)
        self._ensure(int(idx[-1]) + 1)
        i = idx - self._base if self._base else idx
        if int(i[0]) < 0:
            raise RuntimeError("noise requested before the retained window")
        return self._y[i]

    def at_one(self, t_ns: int) -> float:
        """The value at one time (int ns), for look-ups by the timeline."""
        rate = int(round(self.fs_hz))
        i = (t_ns * rate) // 1_000_000_000 if rate == self.fs_hz else int(t_ns * self.fs_hz * 1e-9)
        self._ensure(i + 1)
        if i < self._base:
            raise RuntimeError("noise requested before the retained window")
        return float(self._y[i - self._base])

    def at_ns(self, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:
        """Values at times ``t_ns`` (int64 ns, non-decreasing), held between grid points."""
        return self.at_index(self.grid_index(t_ns, self.fs_hz))


# --- coloured tracker noise (issue 10) ------------------------------------------
#: band of the coloured tracker noise, as fractions of the sampling rate: the ratio
#: RMS-S2S / STD then depends on alpha alone, not on the rate
COLOURED_BAND = (1e-3, 0.45)


def _coloured_sos(alpha: float) -> NDArray[np.float64]:
    """Unit-variance 1/f^alpha filter at rate 1 (the band of :data:`COLOURED_BAND`)."""
    lo, hi = COLOURED_BAND
    sos: NDArray[np.float64] = (tilt_filter_sos(alpha, 0.1, 1.0, lo, hi) if alpha > 0
                                else np.array([[1.0, 0, 0, 1.0, 0, 0]]))
    w, h = ss.sosfreqz(sos, worN=1 << 16)
    sos = sos.copy()
    sos[0, :3] /= np.sqrt(np.mean(np.abs(h) ** 2))
    return sos


def coloured_ratio(alpha: float) -> float:
    """RMS sample-to-sample deviation / STD of unit 1/f^alpha noise (sqrt 2 for white)."""
    sos = _coloured_sos(alpha)
    w, h = ss.sosfreqz(sos, worN=1 << 16)
    p = np.abs(h) ** 2
    return float(np.sqrt(np.mean(p * 2.0 * (1.0 - np.cos(w))) / np.mean(p)))


def coloured_alpha(ratio: float) -> float:
    """The alpha whose 1/f^alpha noise has RMS-S2S / STD = ``ratio``."""
    from scipy.optimize import brentq
    if ratio >= coloured_ratio(0.0) - 1e-9:
        return 0.0
    return float(brentq(lambda a: coloured_ratio(a) - ratio, 0.0, 2.0, xtol=1e-4))


def coloured_filter(rms_s2s: float, std: float) -> tuple[NDArray[np.float64], int]:
    """SOS (output STD ``std``) of the tracker noise and its settling length (samples)."""
    alpha = _alpha_cached(round(rms_s2s / std, 12)) if std > 0 else 0.0
    sos = _coloured_sos(alpha)
    sos[0, :3] *= std
    return sos, int(np.ceil(5.0 / (2.0 * np.pi * COLOURED_BAND[0])))


@functools.lru_cache(maxsize=64)
def _alpha_cached(ratio: float) -> float:
    return coloured_alpha(ratio)


def ou_sos(diffusion: float, tau_s: float, fs_hz: float) -> NDArray[np.float64]:
    """Ornstein-Uhlenbeck walk ``dx = -x / tau dt + sqrt(2 D) dW`` sampled at ``fs_hz``.

    Exact discretisation: ``x_n = rho x_{n-1} + sqrt(D tau (1 - rho^2)) e_n``,
    ``rho = exp(-1 / (tau fs))``, for unit-variance ``e``; stationary variance ``D tau``.
    """
    rho = np.exp(-1.0 / (tau_s * fs_hz))
    g = np.sqrt(diffusion * tau_s * (1.0 - rho * rho))
    return np.array([[g, 0.0, 0.0, 1.0, -rho, 0.0]])


def persistent_sos(velocity_rms: float, velocity_tau_s: float, tau_s: float, fs_hz: float
                   ) -> NDArray[np.float64]:
    """Position whose velocity is an Ornstein-Uhlenbeck process (RMS ``velocity_rms``,
    correlation time ``velocity_tau_s``), itself relaxing with ``tau_s``:
    ``v_n = rho_v v_{n-1} + velocity_rms sqrt(1 - rho_v^2) e_n``,
    ``x_n = rho_x x_{n-1} + v_n / fs``, for unit-variance ``e``.
    """
    rv = np.exp(-1.0 / (velocity_tau_s * fs_hz))
    rx = np.exp(-1.0 / (tau_s * fs_hz))
    g = velocity_rms * np.sqrt(1.0 - rv * rv) / fs_hz
    return np.array([[g, 0.0, 0.0, 1.0, -(rv + rx), rv * rx]])


def band_sos(rms: float, f_lo_hz: float, f_hi_hz: float, fs_hz: float) -> NDArray[np.float64]:
    """Second-order Butterworth band-pass whose output has RMS ``rms`` for unit white input."""
    sos: NDArray[np.float64] = ss.butter(2, [f_lo_hz, f_hi_hz], btype="bandpass", fs=fs_hz,
                                         output="sos")
    _, h = ss.sosfreqz(sos, worN=1 << 15)
    sos[0, :3] *= rms / np.sqrt(np.mean(np.abs(h) ** 2))
    return sos
