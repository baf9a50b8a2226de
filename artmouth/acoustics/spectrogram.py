"""Spectrogram of the acoustic pressure (fig. 20), also the input of the classifier.

Long window (default 16 periods of f1, Blackman-Harris, sidelobes < -90 dB) so that
combination tones a fraction of f1 away from the harmonics are resolved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .stft import P_REF_PA, amplitude_frames, make_stft


@dataclass(frozen=True)
class Spectrogram:
    """Amplitude spectrogram.

    t_s: frame centres (s); f_hz: bin frequencies (Hz, from 0 to fmax);
    amplitude_pa[frame, bin]: sinusoid amplitude (Pa, float32); window_s, hop_s: frame
    length and spacing (s); df_hz: bin spacing; enbw_bins: equivalent noise bandwidth
    of the window in bins (to turn summed squared amplitudes into power).
    """

    t_s: np.ndarray
    f_hz: np.ndarray
    amplitude_pa: np.ndarray
    window_s: float
    hop_s: float
    df_hz: float
    enbw_bins: float

    def level_db(self) -> np.ndarray:
        """Levels in dB re 20 uPa (amplitude)."""
        return 20 * np.log10(np.maximum(self.amplitude_pa, 1e-9) / P_REF_PA)


def spectrogram(x: np.ndarray, rate_hz: float, f1_hz: float, fmax_hz: float,
                window_periods: float = 16.0, hop_periods: float = 4.0,
                window: str = "blackmanharris") -> Spectrogram:
    """Amplitude spectrogram of ``x`` (Pa) up to ``fmax_hz``, computed in float32."""
    sft = make_stft(rate_hz, f1_hz, window_periods, hop_periods, window, fast_len=True,
                    option="detect_window_periods")
    n_bins = min(sft.f_pts, int(np.ceil(fmax_hz / sft.delta_f)) + 2)
    t, amp = amplitude_frames(sft, x, slice(0, n_bins), dtype=np.float32)
    w = np.asarray(sft.win).real
    enbw = len(w) * np.sum(w**2) / np.sum(w) ** 2 * (sft.mfft / len(w))
    return Spectrogram(t, sft.f[:n_bins], amp, sft.m_num / rate_hz, sft.hop / rate_hz,
                       sft.delta_f, float(enbw))


#: The display spectrogram's window (periods of f1, 0.5 s at 400 Hz): its bin spacing is f1 / 200
#: (9 cents), so a partial's main lobe (Blackman-Harris: +-4 bins at -92 dB) spans +-8 Hz at 400 Hz, against
#: +-100 Hz for the detection spectrogram's 16 periods; a 120 s ramp's pitch moves about 1 Hz within it.
DISPLAY_WINDOW_PERIODS = 200.0
#: The display spectrogram's hop (periods of f1): 0.05 s at 400 Hz.
DISPLAY_HOP_PERIODS = 20.0


def display_spectrogram(x: np.ndarray, rate_hz: float, f1_hz: float, fmax_hz: float,
                        window_periods: float = DISPLAY_WINDOW_PERIODS,
                        hop_periods: float = DISPLAY_HOP_PERIODS) -> Spectrogram:
    """The spectrogram a person reads pitch on (fig. 20): :func:`spectrogram` of ``x`` (Pa) up to
    ``fmax_hz`` with a long window (bin spacing f1 / ``window_periods``, Hz) and the same
    Blackman-Harris window, so each partial is a line a few Hz wide, not the detection
    spectrogram's band of about 8 f1 / 16."""
    return spectrogram(x, rate_hz, f1_hz, fmax_hz, window_periods, hop_periods)
