"""Short-time Fourier transforms set up by :class:`scipy.signal.ShortTimeFFT`.

``ShortTimeFFT`` fixes the window, hop, FFT length and the time/frequency axes once;
the transform itself is done here on strided views of the signal, chunk by chunk,
because ``ShortTimeFFT.stft`` loops over slices in Python (seconds for a 120 s
recording). Only interior slices (no padding) are returned; magnitudes are scaled
to the amplitude (Pa) of a sinusoid centred on a bin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.lib.stride_tricks import sliding_window_view
from scipy.signal import ShortTimeFFT, get_window

from artmouth.errors import ArtmouthError, ParameterError

#: Reference pressure for dB levels (Pa).
P_REF_PA = 20e-6
_CHUNK_SAMPLES = 4_000_000  # samples per FFT chunk (bounds memory)
#: The longest FFT an analysis window may need (window samples times the zero padding): 2^22 points, i.e.
#: 32 MiB per transformed frame (complex128 half spectrum) and a window of at most 2^22 samples held.
MAX_FFT_POINTS = 1 << 22


def make_stft(rate_hz: float, f1_hz: float, window_periods: float, hop_periods: float,
              window: str, oversample: int = 1, fast_len: bool = False,
              option: str = "window_periods") -> ShortTimeFFT:
    """A ShortTimeFFT whose window spans ``window_periods`` periods of f1 and whose
    hop is ``hop_periods`` periods (both rounded to whole samples); the FFT length is
    ``oversample`` times the window (rounded up to a fast length if ``fast_len``).

    The FFT length is at most :data:`MAX_FFT_POINTS` (the memory bound); a longer window
    raises :class:`ParameterError` naming ``option`` and the largest window allowed."""
    period = rate_hz / f1_hz
    longest = MAX_FFT_POINTS // oversample  # samples; a power of two: next_fast_len keeps it
    if not window_periods * period <= longest - 0.5:
        raise ParameterError(option, window_periods,
                             f"at most {int((longest - 0.5) / period)} periods of f1 = {f1_hz:g} Hz at "
                             f"{rate_hz:g} Hz: a window of at most {longest} samples (zero-padded "
                             f"{oversample}x to 2^22 FFT points, the memory bound)")
    n = max(4, int(round(window_periods * period)))
    hop = max(1, int(round(hop_periods * period)))
    mfft = n * oversample
    if fast_len:
        mfft = scipy.fft.next_fast_len(mfft, real=True)
    win = get_window(window, n, fftbins=True)
    return ShortTimeFFT(win, hop, rate_hz, fft_mode="onesided", mfft=mfft)


def interior_slices(sft: ShortTimeFFT, n_samples: int) -> tuple[int, int]:
    """Slice index range ``[p0, p1)`` of windows lying wholly inside the signal;
    raises :class:`ArtmouthError` when not even one window fits."""
    p0 = sft.lower_border_end[1]
    p1 = sft.upper_border_begin(n_samples)[1] if n_samples >= sft.m_num else p0
    if p1 <= p0:
        raise ArtmouthError(
            f"recording too short: {n_samples / sft.fs:.4g} s ({n_samples} samples) "
            f"for one analysis window of {sft.m_num / sft.fs:.4g} s ({sft.m_num} samples)")
    return p0, p1


def amplitude_frames(sft: ShortTimeFFT, x: np.ndarray, bins: np.ndarray | slice | None = None,
                     dtype: type = np.float64) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectra of the interior slices: ``(t_s, A)`` with frame-centre times
    (s) and ``A[frame, bin]`` in units of ``x`` (sinusoid amplitude), restricted to
    ``bins`` (indices into ``sft.f``). Equals ``2|sft.stft(x, p0, p1)|/sum(win)``."""
    p0, p1 = interior_slices(sft, len(x))
    n, hop = sft.m_num, sft.hop
    win = (np.asarray(sft.win).real * (2.0 / np.sum(sft.win.real))).astype(dtype)
    start = p0 * hop - sft.m_num_mid
    frames: np.ndarray = sliding_window_view(np.asarray(x, dtype=dtype)[start:], n)[::hop][: p1 - p0]
    sel = slice(None) if bins is None else bins
    n_cols = sft.f_pts if bins is None else len(np.arange(sft.f_pts)[sel])
    out = np.empty((len(frames), n_cols), dtype=dtype)
    step = max(1, _CHUNK_SAMPLES // max(sft.mfft, n))
    for i in range(0, len(frames), step):
        z = scipy.fft.rfft(frames[i:i + step] * win, n=sft.mfft, axis=1)
        out[i:i + step] = np.abs(z[:, sel])
    t = np.arange(p0, p1) * sft.delta_t
    return t, out


def nearest_bins(sft: ShortTimeFFT, freqs_hz: np.ndarray) -> np.ndarray:
    """Index of the FFT bin nearest to each frequency."""
    return np.clip(np.rint(np.asarray(freqs_hz) / sft.delta_f).astype(int), 0, sft.f_pts - 1)


@dataclass(frozen=True)
class ModeAmplitudes:
    """Amplitude of each pipe-mode component over time (the figs. 18-19 data).

    t_s: frame centres (s); mode_hz: mode frequencies (Hz); bin_hz: FFT bin used for
    each mode (Hz); amplitude_pa[frame, mode]: amplitude (Pa); window_s, hop_s.
    """

    t_s: np.ndarray
    mode_hz: np.ndarray
    bin_hz: np.ndarray
    amplitude_pa: np.ndarray
    window_s: float
    hop_s: float

    def level_db(self) -> np.ndarray:
        """Amplitudes as levels in dB re 20 uPa (amplitude, not rms)."""
        return 20 * np.log10(np.maximum(self.amplitude_pa, 1e-12) / P_REF_PA)


def mode_amplitudes(x: np.ndarray, rate_hz: float, f1_hz: float, mode_hz: np.ndarray,
                    window_periods: float = 1.0, hop_periods: float = 1.0,
                    window: str = "boxcar", oversample: int = 4) -> ModeAmplitudes:
    """Amplitudes (Pa) at the FFT bins nearest the mode frequencies, with a window of
    ``window_periods`` periods of f1 (default one period, rectangular: the paper's
    resolution) zero-padded ``oversample`` times."""
    sft = make_stft(rate_hz, f1_hz, window_periods, hop_periods, window, oversample)
    bins = nearest_bins(sft, mode_hz)
    t, amp = amplitude_frames(sft, x, bins)
    return ModeAmplitudes(t, np.asarray(mode_hz, float), sft.f[bins], amp,
                          sft.m_num / rate_hz, sft.hop / rate_hz)
