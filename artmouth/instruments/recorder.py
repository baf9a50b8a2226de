"""Jet-drive model of a recorder (alto), compiled and streaming.

The model belongs to the Verge / Fabre / Auvray family of jet-drive models of
flute-like instruments. It is advanced one acoustic sample at a time by the
compiled :func:`recorder_step` (the rig kernel calls it) or by blocks with
:func:`drive` for a prescribed mouth pressure Pm(t).

Three jet models share the windway, the source and the resonators below (``jet.model``). The
shipped heads (``jetdrive_chamfered`` / ``jetdrive_straight``, :mod:`artmouth.defaults`) take their
jet from its linear stability (``stability``: :mod:`.jet_response`, :mod:`.jet_stability`). The
Strouhal filter chain described first (``filters``) is the first wave's fitted model, kept in the
``chamfered`` / ``straight`` heads to compare with; ``jet-drive`` is the published constant-growth model.

Equations (SI units; rho the ambient air density)
-------------------------------------------------
Windway (channel of length lc, exit height h, width bw)::

    rho*lc * dUj/dt = Pm - rho/2 * Uj|Uj|          (Bernoulli with inertia)
    Q_mouth = S_eff * Uj,   S_eff = Cd * h * bw      (flow leaving the mouth)

In steady state Uj = sqrt(2 Pm / rho) (the paper's eq. 14) and the flow is the
quasi-static alpha*sqrt(Pm), alpha = S_eff*sqrt(2/rho) (:meth:`static_flow`).
The inertia time constant lc/Uj (a few ms) is what the mouth cavity sees of the
instrument's dynamics; the acoustic pressure at the flue exit is neglected in
the windway (it is tens of Pa against Pm).

Jet (receptivity, amplification, convection; de la Cuadra, Verge, Auvray)::

    eta(t) = G0(Uj) * (h/Uj) * [H_St * v](t - tau),   v = Q/Sm,  Sm = W*bw_window
    tau    = W / (kappa * Uj)
    G0(Uj) = exp(alpha_i(Uj) * W),   alpha_i(Uj) = alpha_i,ref * (Uj/U_ref)**q
    H_St(s) = wc^2 / (s^2 + s*wc/Qh + wc^2),      wc = St_c * Uj / b

``h/Uj * v`` is the receptivity (transverse velocity imposed at the flue exit
turned into a displacement), ``G0`` the spatial growth of the sinuous
instability over W at low Strouhal number, and ``H_St`` the Strouhal
dependence of the jet response. The hydrodynamic response of a jet of
half-width b is governed by St = omega*b/Uj: the growth stops beyond a cut-off
Strouhal number (Mattingly & Criminale; de la Cuadra's measurements) and the
phase velocity of the perturbations drops when St rises. ``H_St`` gives both:
its gain falls as (wc/omega)^2 above wc and it adds a phase lag (a lower
effective convection velocity) that grows with St. A high-pass s/(s + wl),
wl = St_l*Uj/b, makes the growth vanish at very low St, and a
non-minimum-phase biquad (corner St_a, zeros rz*St_a, gain 1/rz^2 above)
adds the extra 2 pi of phase lag of the next hydrodynamic branch: this is what
places the higher hydrodynamic mode (whistle tones, Uj/(f W) ~ 3-4) just below
the main regime. A constant amplification (openwind's jet) makes the whistle
tones loud instead.

*Jet-velocity dependent growth* (``jet.growth_exponent`` q,
``jet.growth_ref_velocity_m_s`` U_ref). The growth rate of the instability
scales with the inverse thickness of the shear layers that leave the flue
exit, and these are the boundary layers of the windway: thin (Blasius,
delta ~ sqrt(nu*lc/Uj), i.e. q = 1/2) at high jet velocity, a nearly developed
Poiseuille-like profile with viscous damping of the perturbations at low
Reynolds number. Across the recorder range (Re_h = Uj*h/nu ~ 300 at theta 3,
~1200 at theta 10) the exit profile goes from one to the other, so the
effective exponent is larger than 1/2 (calibrated q ~ 1.4 with chamfers,
see ``data/geometries``; 0.7 without chamfers). This is the only term of the loop gain that
depends on Uj and not on St; it is needed because the Strouhal filters alone
cannot tell pipe mode 2 at theta ~ 9 (the regime change) from pipe mode 1 at
theta ~ 4.5 (the onset of the main regime) - they have the same St. With it
the main regimes are strongly amplified (G0 ~ 7 at theta 9.5) while the jet
barely amplifies at the whistle-tone velocities (G0 ~ 1.5 at theta 3), so
the whistle tones only just pass their oscillation threshold and stay weak,
as measured on real recorders (Ferrand et al., sec. V).

``b`` and the St corners depend on the flue geometry: chamfers at the flue
exit let the shear layers separate smoothly and give a thicker, more
Bickley-like jet (larger b); a straight channel gives a thinner jet with
steeper shear layers whose instability extends to higher frequencies (see
``data/geometries``).

*The published jet-drive model* (``jet.model: jet-drive``; Verge et al. 1997, Auvray et al.
2012, openwind): no Strouhal filter, a constant growth and a pure convective delay, with
either Verge's receptivity (above, ``receptivity: verge``) or Fletcher's (``fletcher``): the
jet follows the acoustic displacement xi = int v dt and its instability wave, growing and
decaying, cancels that displacement at the flue exit (Fletcher 1976)::

    eta(t) = xi(t) - cosh(alpha_i L) * xi(t - L/(kappa Uj))

*Chamfers* (``flue.chamfer_m``, ``flue.chamfer_angle_deg``; :func:`jet_length_m`): the jet
separates at the chamfers' upstream edge and flies L = W + chamfer_m to the labium, which
lengthens the delay, the growth and the dipole distance together (W above is L wherever
the jet is concerned; theta and the window area keep the nominal W). The shipped
``jetdrive_chamfered`` / ``jetdrive_straight`` heads differ only in this dimension
(docs/recorder-parameters.md).

Source at the labium (jet-drive: the jet flow divided by the labium,
Verge et al. 1997; Fabre et al.)::

    dp_src = (rho * delta_d * bw / Sm) * b * Uj * d/dt tanh((eta - y0)/b)
    delta_d = F_d * (4/pi) * sqrt(2 h W)   (effective distance between the dipole sources)

with y0 the labium offset relative to the flue axis. (4/pi)sqrt(2hW) is
Verge's two-dimensional estimate (3.8 mm here); ``labium.dipole_factor`` F_d
lumps what the 2-D estimate leaves out - the jet flow entrained at the
labium, the actual window area and, above all, the flue exit: chamfers
widen the exit and the region over which the jet flow is injected, and the
paper's chamfered recorder "sounds louder on both regimes". F_d is
calibrated (chamfered 3.8, delta_d = 14.6 mm, of the order of the window's
end correction; straight see its file).

*Source strength and hysteresis.* The regime change 1 -> 2 is the onset of
pipe mode 2 inside the saturated mode-1 regime; the way back is the end of
the mode-2 regime when mode 1 regrows in it. Both regimes share one
saturating non-linearity (the tanh of the jet): the stronger the loop gain,
the deeper the saturation of the established regime and the more it
suppresses the growth of the other mode, so the hysteresis widens. Measured
on the model (120 s ramps, chamfered head): scaling the source by 0.5, 1, 2
and 4 gives theta_up/theta_down = 1.06, 1.11, 1.16, 1.23, whereas the labium
offset, the vortex losses and kappa leave the ratio at 1.08-1.12. The
paper's two heads (1.23 with chamfers, 1.06 without) are thus a louder and a
weaker source, which is what the paper reports. Wider hysteresis by a
stronger source is only possible because the growth law above keeps the
low-velocity regimes weak.

Vortex shedding at the labium (non-linear losses)::

    dp_l = -rho/2 * (Q / (alpha_v * Sm))^2 * sgn(Q)

Turbulence noise, a dipole source growing like the dynamic pressure::

    dp_n = c_n * rho/2 * Uj^2 * n(t),  n unit-variance noise low-passed at f_n

(n is an Irwin-Hall deviate, the sum of the four 16-bit words of one
generator draw, normalised to unit variance: after the one-pole low-pass it
is Gaussian for all practical purposes, and it costs one draw per sample.)

Resonator: the pipe seen from the window is a modal input admittance::

    Q = Y(s) * (dp_src + dp_n + dp_l),   Y(s) = sum_n A_n s / (s^2 + s w_n/Q_n + w_n^2)

(f_n, Q_n, A_n from ``data/fingerings``, fitted by ``tools/fit_bore_modes.py`` to the
input admittance that openwind computes for the alto bore and tone holes of
``data/bores/alto_recorder.yaml``, window inertance and radiation added; see
docs/recorder-sound.md). Each mode is a bilinear 2-pole
section prewarped at w_n, so the resonance frequencies are exact at any rate.
The losses depend on Q at the same instant; with the direct feed-through of
the bilinear sections the implicit equation is a quadratic solved in closed
form, so there is no extra delay in the loop.

The microphone (output ``p_acoustic_pa``) reads the modal pressure inside the
bore at ``mic_position`` (fraction of the effective length from the window),
``p = sum_n Zc sin(n pi x) (dq_n/dt) / w_n`` with Zc = rho c / S_bore: each
modal flow q_n (flow through the window) is a velocity antinode there and the
standing wave gives its pressure at x.

Sampling rate
-------------
The control rate of the rig is 25 kHz; the acoustic (output) rate defaults to
**50 kHz** (two acoustic samples per control sample) and must be at least
40 kHz. The jet-drive loop runs at ``oversampling`` (default 2, with the band-limited
source: :data:`BAND_LIMITED`; :data:`FORMER_SCHEME` is 1 without it, which aliases) times that
rate and, when above 1, the microphone pressure is decimated by a linear-phase FIR (Kaiser,
pass band to 0.35 fs_out, 80 dB from fs_out/2; its (N-1)/2-sample latency is
outside the loop). The model checks that the shortest convective delay (at
``pm_max_pa``) spans at least 4 internal samples (cubic interpolation plus
the source's 2-sample spreading), that the longest fits the delay line at the
lowest pressure used, and that every mode is below 0.4 * the output rate.

Band-limited source. Sampled naively, d/dt tanh(z) is a train of near-impulses
when the jet switches sides within a sample (eta >> b at high pressure), whose
flat spectrum folds into the band at |k f0 - j fs| (measured: -19 dB re the
fundamental in the Eb ramp). Over each internal step z is taken linear, the
change of the jet flow dT = tanh(z1) - tanh(z0) is placed at its centroid in
time (exact first moment through G(z) = z tanh z - log cosh z) and spread over
4 samples by the cubic B-spline; the B-spline's spectrum sinc^4(f/fs_int)
nulls what would fold near multiples of the internal rate, the FIR removes
the rest above fs_out/2, and the B-spline's 2-sample delay is taken off the
convective delay so the loop's phase is unchanged (``band_limited=False`` and
``oversampling=1`` give the former scheme; bench/bench_aliasing.py compares).

Noise is drawn from :mod:`artmouth.rng` (xoshiro256** in a ``uint64[4]``
state), exactly one generator word per acoustic sample, so a run is identical
whatever its block sizes.

Speed
-----
``tanh`` is evaluated by its [7/6] Pade approximant clipped to +-1 where it
reaches 1 (continuous, monotonic, error < 1e-4): the libm call and the polar
normal draw were ~75 ns of the ~190 ns a sample cost. The jet gain G0(Uj)*h/Uj
is cached with the Uj-dependent filter coefficients, and the sum of the modal
states that the next sample's implicit loss equation needs is carried in the
state (one pass over the modes per sample). bench/bench_recorder.py measures
the 120 s ramp alone and coupled to the simulated rig, against openwind in the
same run (the oversampled, band-limited loop costs about twice the former one).

Calibration (120 s up/down ramp 1.5 -> 14 -> 1.5 in theta, G4, seed 1; plain
STFT of tests/instruments; see data/geometries for the values)
-----------------------------------------------------------------------------
The thresholds are set mainly by the Strouhal corners (all thresholds scale
like 1/b), the hysteresis width by the source strength F_d and the growth
G0 at the transitions, the whistle tones by the Strouhal filters together
with the growth exponent q. The jet parameters were fitted by a local random
search on the ramp measurements (thresholds, whistle level/position/mode,
onset of the main regime above theta 4.5), and for the straight head with
the help of the linear stability map (the roots of 1 = L(s) continued from
each pipe pole). Results (seed 1; seed 2 gives the same thresholds within
0.05 and whistle levels within 5 dB; the main regime starts at theta 4.58
with chamfers, 4.79 without):

==========  ========  ==========  ==========================================  ============
geometry    theta_up  theta_down  whistle tone (ramp, 2.8 < theta < 4.3)      continuation
==========  ========  ==========  ==========================================  ============
chamfered   10.59     8.83        pipe mode 1, theta 3.0, -24.8 dB re main     10.5-10.75 up, 8.75-9.0 down
straight    9.32      8.87        pipe mode 2, theta 3.7, -22.5 dB re main     9.0-9.25 up, 8.75-9.0 down
==========  ========  ==========  ==========================================  ============

Paper (Ferrand et al., sec. V): 10.6 / 8.6 with chamfers, 8.9 / 8.4 without;
whistle tones at theta 3-4 on pipe mode 1 with chamfers, 2 without.

Why the whistle tones change pipe mode: with chamfers the jet response is
strongly dispersive (the biquad compresses the hydrodynamic branches, and
the second branch of pipe mode 1 falls at theta ~3); without chamfers the
convection is a plain delay at about half the jet velocity (kappa 0.54, the
Kelvin-Helmholtz value of thin shear layers, dispersion off), so the second
branch of pipe mode 2 (ratio ~ (phi0 + 2 pi)/phi0 below its main branch, in
n/theta) falls at theta 3.4-4.0 while that of pipe mode 1 falls below 2.2,
where G0(Uj) is too small for it to sound. The same branch of pipe mode 4
(theta ~ 7.5) is what limits the growth exponent of the straight head
(q 0.7): with a steeper law it captures the down ramp after mode 2 ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from artmouth import rng as _rng
from artmouth.constants import air_density, air_viscosity
from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY
from artmouth.errors import InputFileError, ParameterError
from artmouth.kernels import recorder as K
from artmouth.kernels.recorder import drive, recorder_step
from artmouth.yamlio import load_yaml

from .datafiles import find

SPEED_OF_SOUND = 343.2  #: m/s at 20 degC
MIN_ACOUSTIC_RATE_HZ = 40_000.0
DEFAULT_ACOUSTIC_RATE_HZ = 50_000.0
CONTROL_RATE_HZ = 25_000.0
DEFAULT_OVERSAMPLING = 2    #: sub-steps of the loop per output sample (bench/bench_aliasing.py)
#: the band-limited scheme (alias-free sound), the default: 2 sub-steps, centroid + B-spline source, decimation
#: FIR (>= 60 dB alias-free, docs/recorder-sound.md). ``FORMER_SCHEME`` is the aliasing one (comparisons only).
BAND_LIMITED = {"oversampling": 2, "band_limited": True}
FORMER_SCHEME = {"oversampling": 1, "band_limited": False}
MAX_OVERSAMPLING = 8
DECIMATION_PASS = 0.35      #: pass band of the decimation FIR, fraction of the output rate
DECIMATION_STOP = 0.5       #: stop band from the output Nyquist frequency
DECIMATION_ATTEN_DB = 80.0  #: stop-band attenuation (Kaiser design)
SOURCE_SPREAD_DELAY = 2.0   #: delay (internal samples) of the cubic B-spline spreading of the source


def decimation_taps(oversampling: int, pass_frac: float = DECIMATION_PASS, stop_frac: float = DECIMATION_STOP,
                    atten_db: float = DECIMATION_ATTEN_DB) -> np.ndarray:
    """Linear-phase low-pass FIR (Kaiser-windowed sinc) at the internal rate M*fs_out.

    Pass band 0..pass_frac*fs_out, stop band from stop_frac*fs_out with
    ``atten_db`` attenuation; unit gain at DC. Empty for M = 1 (no decimation).
    """
    m = int(oversampling)
    if m == 1:
        return np.zeros(0)
    dw = 2.0 * math.pi * (stop_frac - pass_frac) / m          # transition width (rad/sample)
    a = atten_db + 3.0                                         # margin: Kaiser's estimates are a little short
    n = int(math.ceil((a - 7.95) / (2.285 * dw))) + 1
    n += 1 - n % 2                                             # odd: integer group delay
    beta = 0.1102 * (a - 8.7)
    fc = 0.5 * (pass_frac + stop_frac) / m                     # cut-off, cycles per internal sample
    k = np.arange(n) - (n - 1) / 2.0
    h = 2.0 * fc * np.sinc(2.0 * fc * k) * np.kaiser(n, beta)
    return h / np.sum(h)


# ---------------------------------------------------------------------------
# data files
# ---------------------------------------------------------------------------
@dataclass
class Mode:
    f: float  #: resonance frequency (Hz)
    Q: float  #: quality factor
    A: float  #: modal amplitude (m^3 Pa^-1 s^-2): Y_n(s) = A s/(s^2 + s w/Q + w^2)


@dataclass
class Fingering:
    name: str
    modes: list[Mode]
    bore_diameter_m: float = 0.0195
    mic_position: float = 0.2
    source: str = "<dict>"
    note: str = ""
    provenance: dict = field(default_factory=dict)  #: where the modes come from (bore, solver, fit)


@dataclass
class Geometry:
    name: str
    W_m: float
    h_m: float
    width_m: float
    channel_length_m: float
    discharge_coefficient: float
    window_width_m: float
    half_width_over_h: float
    kappa: float
    alpha_i_h: float
    strouhal_growth: float
    growth_q: float
    strouhal_dispersion: float
    dispersion_q: float
    dispersion_zero_ratio: float
    strouhal_low: float
    y0_over_h: float
    growth_exponent: float
    growth_ref_velocity_m_s: float
    vortex_alpha: float
    dipole_factor: float
    turbulence_coefficient: float
    noise_corner_hz: float
    source: str = "<dict>"
    extra: dict = field(default_factory=dict)
    #: "filters": the calibrated filter chain (Strouhal corners, dispersion biquad, kappa, growth law);
    #: "stability": the jet's response from the linear stability of its profile (instruments/jet_response.py);
    #: "jet-drive": the published constant-growth jet (kappa, alpha_i h; no Strouhal filter) with
    #: the receptivity below (docs/recorder-parameters.md)
    jet_model: str = "filters"
    #: chamfers at the flue exit: size along the channel axis (m; 0: a straight, sharp-edged exit) and
    #: angle to the axis (deg). Mechanism (:func:`jet_length_m`): the jet separates at the chamfers'
    #: upstream edge, so its free length is W + chamfer_m.
    chamfer_m: float = 0.0
    chamfer_angle_deg: float = 45.0
    #: "verge": eta = G0 (h/Uj) v(t - tau) (Verge et al. 1997); "fletcher": the jet follows the acoustic
    #: displacement xi = int v dt and its instability wave cancels it at the exit,
    #: eta = xi(t) - cosh(alpha_i W) xi(t - tau) (Fletcher 1976). Read by jet.model jet-drive and stability.
    receptivity: str = "verge"


JET_MODELS = ("filters", "stability", "jet-drive")
RECEPTIVITIES = ("verge", "fletcher")
#: laminar flow leaving the channel separates at an expansion steeper than this (deg): the chamfer
#: mechanism of :func:`jet_length_m` holds from here to a right-angled step
CHAMFER_ANGLE_RANGE_DEG = (15.0, 90.0)
MAX_JET_FIT_ERROR_DB = 1.0  #: largest error of the stability jet's FIR against its response (dB)
XI_LEAK_HZ = 5.0  #: corner of the leak of Fletcher's acoustic-displacement integrator (Hz; 0.7 deg at f1 392 Hz)
#: the fields jet.model: jet-drive reads (the filter chain's take neutral values and are unused)
JET_DRIVE_FIELDS = ("kappa", "alpha_i_h", "y0_over_h", "half_width_over_h", "receptivity")


def jet_length_m(geo: Geometry) -> float:
    """Free length of the jet, from its separation point to the labium (m).

    A flue exit with chamfers is an expansion the channel's laminar boundary layers cannot follow
    (the angle is at least :data:`CHAMFER_ANGLE_RANGE_DEG`'s 15 deg, against the few degrees an attached
    laminar diffuser flow tolerates): the flow separates at the chamfers' upstream edge, where the
    channel of height h ends, and the jet flies W + chamfer_m to the labium with the channel's
    profile. This lengthens the convective delay, the spatial growth exp(alpha_i L) and the dipole
    distance (4/pi) sqrt(2 h L) together. A straight exit (chamfer_m = 0) gives W.
    """
    return geo.W_m + geo.chamfer_m


def _load_yaml(path: Path) -> dict:
    """A fingering or geometry file, read like every YAML of artmouth (duplicate keys, aliases refused)."""
    data = load_yaml(path)
    if not isinstance(data, dict):
        raise InputFileError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def _num(src: str, d: dict, key: str, fieldname: str, *, positive=True, lo=None, hi=None,
         default=None) -> float:
    if key not in d or d[key] is None:
        if default is not None:
            return float(default)
        raise InputFileError(f"{src}: field {fieldname} is missing")
    v = d[key]
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputFileError(f"{src}: field {fieldname} = {v!r} is not a number") from None
    if not math.isfinite(x):
        raise InputFileError(f"{src}: field {fieldname} = {v!r} must be finite")
    if positive and x <= 0.0:
        raise InputFileError(f"{src}: field {fieldname} = {v!r} must be > 0")
    if lo is not None and x < lo:
        raise InputFileError(f"{src}: field {fieldname} = {v!r} must be >= {lo}")
    if hi is not None and x > hi:
        raise InputFileError(f"{src}: field {fieldname} = {v!r} must be <= {hi}")
    return x


def _sub(src: str, d: dict, key: str) -> dict:
    v = d.get(key, {})
    if v is None:
        v = {}
    if not isinstance(v, dict):
        raise InputFileError(f"{src}: field {key} = {v!r} must be a mapping")
    return v


def parse_fingering(data: dict, source: str = "<dict>") -> Fingering:
    """Validate a fingering mapping (as read from YAML) into a :class:`Fingering`."""
    modes_raw = data.get("modes")
    if modes_raw is None:
        raise InputFileError(f"{source}: field modes is missing")
    if not isinstance(modes_raw, list) or len(modes_raw) == 0:
        raise InputFileError(f"{source}: field modes = {modes_raw!r} must be a non-empty list")
    if len(modes_raw) > K.MAX_MODES:
        raise InputFileError(f"{source}: field modes has {len(modes_raw)} entries, at most {K.MAX_MODES}")
    modes = []
    for i, m in enumerate(modes_raw):
        if not isinstance(m, dict):
            raise InputFileError(f"{source}: field modes[{i}] = {m!r} must be a mapping with f, Q, A")
        modes.append(Mode(f=_num(source, m, "f", f"modes[{i}].f"),
                          Q=_num(source, m, "Q", f"modes[{i}].Q"),
                          A=_num(source, m, "A", f"modes[{i}].A")))
    for i in range(1, len(modes)):
        if modes[i].f <= modes[i - 1].f:
            raise InputFileError(f"{source}: field modes[{i}].f = {modes[i].f!r} must be above "
                                 f"modes[{i - 1}].f = {modes[i - 1].f!r}")
    pipe = _sub(source, data, "pipe")
    return Fingering(
        name=str(data.get("name", Path(source).stem)),
        modes=modes,
        bore_diameter_m=_num(source, pipe, "bore_diameter_m", "pipe.bore_diameter_m", hi=0.2, default=0.0195),
        mic_position=_num(source, pipe, "mic_position", "pipe.mic_position", hi=1.0, default=0.2),
        source=source,
        note=str(data.get("note", "")),
        provenance=_sub(source, data, "provenance"),
    )


def _receptivity(source: str, jet: dict) -> str:
    """Pop and check ``jet.receptivity`` (default Verge's)."""
    receptivity = jet.pop("receptivity", "verge")
    if receptivity not in RECEPTIVITIES:
        raise InputFileError(f"{source}: field jet.receptivity = {receptivity!r} must be one of "
                             f"{', '.join(RECEPTIVITIES)}")
    return receptivity


def parse_geometry(data: dict, source: str = "<dict>") -> Geometry:
    """Validate a geometry mapping (as read from YAML) into a :class:`Geometry`.

    With ``jet.model: stability`` the jet's response comes from its linear stability and only
    ``jet.half_width_over_h`` and ``jet.y0_over_h`` are read from ``jet`` (the filter chain's fields
    take neutral values and are unused)."""
    flue = _sub(source, data, "flue")
    jet = dict(_sub(source, data, "jet"))
    model = jet.pop("model", "filters")
    if model not in JET_MODELS:
        raise InputFileError(f"{source}: field jet.model = {model!r} must be one of {', '.join(JET_MODELS)}")
    receptivity = "verge"
    if model == "stability":
        unused = sorted(set(jet) - {"half_width_over_h", "y0_over_h", "receptivity"})
        if unused:
            raise InputFileError(f"{source}: field jet.{unused[0]} is not used with jet.model: stability")
        receptivity = _receptivity(source, jet)
        jet.update(kappa=0.5, alpha_i_h=0.0, strouhal_growth=1.0, growth_q=0.7, strouhal_dispersion=0.0,
                   dispersion_q=1.0)
    elif model == "jet-drive":
        unused = sorted(set(jet) - set(JET_DRIVE_FIELDS))
        if unused:
            raise InputFileError(f"{source}: field jet.{unused[0]} is not used with jet.model: jet-drive")
        receptivity = _receptivity(source, jet)
        # the Bickley half-width of a developed (Poiseuille) exit profile, 2h/5 (Verge et al. 1997)
        jet.setdefault("half_width_over_h", 0.4)
        jet.update(strouhal_growth=1.0, growth_q=0.7, strouhal_dispersion=0.0, dispersion_q=1.0)
    lab = _sub(source, data, "labium")
    noise = _sub(source, data, "noise")
    s = source
    width = _num(s, flue, "width_m", "flue.width_m", hi=0.1)
    chamfer = _num(s, flue, "chamfer_m", "flue.chamfer_m", positive=False, lo=0.0, hi=0.005, default=0.0)
    chamfer_angle = _num(s, flue, "chamfer_angle_deg", "flue.chamfer_angle_deg", lo=CHAMFER_ANGLE_RANGE_DEG[0],
                         hi=CHAMFER_ANGLE_RANGE_DEG[1], default=45.0)
    geo = Geometry(
        name=str(data.get("name", Path(source).stem)),
        W_m=_num(s, data, "W_m", "W_m", hi=0.05),
        h_m=_num(s, flue, "h_m", "flue.h_m", hi=0.01),
        width_m=width,
        channel_length_m=_num(s, flue, "channel_length_m", "flue.channel_length_m", positive=False, lo=0.0, hi=0.5),
        discharge_coefficient=_num(s, flue, "discharge_coefficient", "flue.discharge_coefficient", hi=1.0),
        window_width_m=_num(s, data, "window_width_m", "window_width_m", hi=0.1, default=width),
        half_width_over_h=_num(s, jet, "half_width_over_h", "jet.half_width_over_h", hi=2.0),
        kappa=_num(s, jet, "kappa", "jet.kappa", hi=1.0),
        alpha_i_h=_num(s, jet, "alpha_i_h", "jet.alpha_i_h", positive=False, lo=0.0, hi=5.0),
        strouhal_growth=_num(s, jet, "strouhal_growth", "jet.strouhal_growth", hi=10.0),
        growth_q=_num(s, jet, "growth_q", "jet.growth_q", hi=20.0),
        strouhal_dispersion=_num(s, jet, "strouhal_dispersion", "jet.strouhal_dispersion",
                                 positive=False, lo=0.0, hi=10.0),
        dispersion_q=_num(s, jet, "dispersion_q", "jet.dispersion_q", hi=50.0),
        dispersion_zero_ratio=_num(s, jet, "dispersion_zero_ratio", "jet.dispersion_zero_ratio",
                                   lo=1.0, hi=10.0, default=1.0),
        strouhal_low=_num(s, jet, "strouhal_low", "jet.strouhal_low", positive=False, lo=0.0, hi=10.0,
                          default=0.0),
        y0_over_h=_num(s, jet, "y0_over_h", "jet.y0_over_h", positive=False, lo=-2.0, hi=2.0),
        growth_exponent=_num(s, jet, "growth_exponent", "jet.growth_exponent", positive=False, lo=0.0,
                             hi=2.0, default=0.0),
        growth_ref_velocity_m_s=_num(s, jet, "growth_ref_velocity_m_s", "jet.growth_ref_velocity_m_s",
                                     hi=100.0, default=15.0),
        vortex_alpha=_num(s, lab, "vortex_alpha", "labium.vortex_alpha", hi=1.0),
        dipole_factor=_num(s, lab, "dipole_factor", "labium.dipole_factor", hi=5.0, default=1.0),
        turbulence_coefficient=_num(s, noise, "turbulence_coefficient", "noise.turbulence_coefficient",
                                    positive=False, lo=0.0, hi=1.0),
        noise_corner_hz=_num(s, noise, "corner_hz", "noise.corner_hz", default=4000.0),
        source=source,
        jet_model=model,
        chamfer_m=chamfer,
        chamfer_angle_deg=chamfer_angle,
        receptivity=receptivity,
    )
    if model == "jet-drive":  # no Strouhal filter: a constant growth and a pure convective delay
        geo = _replace(geo, "strouhal_growth", 0.0)
    return geo


def load_fingering(name_or_path: str) -> Fingering:
    """Load a fingering preset by name (``data/fingerings/<name>.yaml``) or path."""
    path = find("fingerings", name_or_path, "fingering")
    return parse_fingering(_load_yaml(path), str(path))


def load_geometry(name_or_path: str) -> Geometry:
    """Load a flue-geometry preset by name (``data/geometries/<name>.yaml``) or path."""
    path = find("geometries", name_or_path, "geometry")
    return parse_geometry(_load_yaml(path), str(path))


# ---------------------------------------------------------------------------
# the model
# ---------------------------------------------------------------------------
class RecorderModel:
    """A recorder (fingering + flue geometry) as compiled, streaming state.

    Parameters
    ----------
    fingering, geometry:
        preset names (``"G4_bore"``, ``"Eb_bore"``, ``"G4"``, ``"Eb"``; ``"jetdrive_chamfered"``,
        ``"jetdrive_straight"``, ``"chamfered"``, ``"straight"``), paths to YAML files, or already
        parsed :class:`Fingering` / :class:`Geometry`; default :mod:`artmouth.defaults`.
    acoustic_rate_hz:
        sample rate of the acoustic model (default 50 kHz, >= 40 kHz).
    seed:
        seed of the turbulence noise generator.
    pm_max_pa:
        highest mouth pressure the model must handle (sets the shortest delay).
    pm_min_pa:
        lowest pressure at which the convective delay must still be exact (the
        delay is clamped below; the jet is then negligible).
    temperature_k:
        air temperature (sets the speed of sound; and the density, dry air at 1 atm, unless
        ``air_density_kg_m3`` is given).
    air_density_kg_m3:
        air density (kg/m^3), e.g. moist air of the protocol's environment
        (:mod:`artmouth.environment`); None: dry air at ``temperature_k`` and 1 atm.
    oversampling:
        sub-steps M of the jet-drive loop per output sample (internal rate
        M*acoustic_rate_hz); the microphone pressure is decimated by
        :func:`decimation_taps` so the non-linear source does not alias
        (1: the loop at the output rate, no filter).
    band_limited:
        place each step's change of the jet flow at its centroid and spread it
        by a cubic B-spline (the source cannot alias near multiples of the
        internal rate; default); False: the plain first difference of the tanh (aliases).
    windway_back_action:
        the acoustic pressure in the window acts back on the windway flow (default; only with a
        windway, ``channel_length_m`` > 0). False: the mouth pressure alone drives it.
    overrides:
        geometry fields to replace (e.g. ``kappa=0.42``), for calibration studies.

    Attributes ``params`` (float64), ``state`` (float64) and ``rng`` (uint64[4])
    are what :func:`recorder_step` and :func:`drive` take.
    """

    def __init__(self, fingering=DEFAULT_FINGERING, geometry=DEFAULT_GEOMETRY,
                 acoustic_rate_hz=DEFAULT_ACOUSTIC_RATE_HZ, seed=0, pm_max_pa=5000.0, pm_min_pa=1.0,
                 temperature_k=293.15, air_density_kg_m3=None,
                 oversampling=DEFAULT_OVERSAMPLING, band_limited=True, windway_back_action=True, **overrides):
        self.fingering = fingering if isinstance(fingering, Fingering) else load_fingering(fingering)
        geo = geometry if isinstance(geometry, Geometry) else load_geometry(geometry)
        for k, v in overrides.items():
            if not hasattr(geo, k) or k in ("name", "source", "extra", "jet_model", "receptivity"):
                raise ParameterError(k, v, "a numeric field of Geometry")
            geo = _replace(geo, k, float(v))
        self.geometry = geo
        try:
            fs = float(acoustic_rate_hz)
        except (TypeError, ValueError):
            raise ParameterError("acoustic_rate_hz", acoustic_rate_hz, "a number >= 40000") from None
        if not (fs >= MIN_ACOUSTIC_RATE_HZ) or not math.isfinite(fs):
            raise ParameterError("acoustic_rate_hz", acoustic_rate_hz,
                                 f">= {MIN_ACOUSTIC_RATE_HZ:.0f} Hz (control rate 25 kHz; jet delay and modes)")
        if not (pm_max_pa > pm_min_pa > 0.0):
            raise ParameterError("pm_max_pa", pm_max_pa, f"> pm_min_pa = {pm_min_pa} > 0")
        self.acoustic_rate_hz = fs
        if isinstance(oversampling, bool) or not isinstance(oversampling, (int, np.integer)) \
                or not 1 <= int(oversampling) <= MAX_OVERSAMPLING:
            raise ParameterError("oversampling", oversampling, f"an integer 1..{MAX_OVERSAMPLING}")
        self.oversampling = int(oversampling)
        self.internal_rate_hz = fs * self.oversampling
        self.band_limited = bool(band_limited)
        self.seed = int(seed)
        self.pm_max_pa = float(pm_max_pa)
        self.pm_min_pa = float(pm_min_pa)
        if air_density_kg_m3 is not None and not 0.5 <= air_density_kg_m3 <= 1.6:
            raise ParameterError("air_density_kg_m3", air_density_kg_m3, "a density of air in [0.5, 1.6] kg/m^3")
        self.rho = air_density(temperature_k) if air_density_kg_m3 is None else float(air_density_kg_m3)
        self.c = SPEED_OF_SOUND * math.sqrt(temperature_k / 293.15)
        self.temperature_k = float(temperature_k)
        self.windway_back_action = bool(windway_back_action)
        self.params = self._build_params()
        self._check_rate()
        self.reset(seed)

    # ---- construction -----------------------------------------------------
    def _build_params(self) -> np.ndarray:
        g, fg, rho = self.geometry, self.fingering, self.rho
        fs = self.internal_rate_hz  # the loop runs at M * the output rate
        p = np.zeros(K.N_PARAMS)
        p[K.P_OS] = self.oversampling
        p[K.P_BLSRC] = SOURCE_SPREAD_DELAY if self.band_limited else 0.0
        taps = decimation_taps(self.oversampling)
        if len(taps) > K.MAX_TAPS:
            raise ParameterError("oversampling", self.oversampling, f"a factor whose FIR fits {K.MAX_TAPS} taps")
        p[K.P_NTAPS] = len(taps)
        p[K.P_TAPS0:K.P_TAPS0 + len(taps)] = taps
        self.decimation_delay_s = (len(taps) - 1) / 2.0 / fs if len(taps) else 0.0
        p[K.P_FS] = fs
        p[K.P_DT] = 1.0 / fs
        p[K.P_RHO] = rho
        wj = jet_length_m(g)
        self.jet_length_m = wj
        p[K.P_W] = wj
        p[K.P_H] = g.h_m
        bj = g.half_width_over_h * g.h_m
        p[K.P_BJ] = bj
        p[K.P_SEFF] = g.discharge_coefficient * g.h_m * g.width_m
        sm = g.W_m * g.window_width_m
        p[K.P_INV_SM] = 1.0 / sm
        p[K.P_KAPPA] = g.kappa
        p[K.P_G0] = math.exp(g.alpha_i_h * wj / g.h_m)
        p[K.P_AIW] = g.alpha_i_h * wj / g.h_m
        p[K.P_GEXP] = g.growth_exponent
        p[K.P_GUREF] = g.growth_ref_velocity_m_s
        p[K.P_WG_COEF] = g.strouhal_growth / bj
        p[K.P_QG] = g.growth_q
        p[K.P_WA_COEF] = g.strouhal_dispersion / bj
        p[K.P_QA] = g.dispersion_q
        p[K.P_RZ] = g.dispersion_zero_ratio
        p[K.P_WL_COEF] = g.strouhal_low / bj
        p[K.P_Y0] = g.y0_over_h * g.h_m
        p[K.P_INV_BJ] = 1.0 / bj
        if g.receptivity == "fletcher":
            p[K.P_RECEPT] = 1.0
            p[K.P_G0] = math.cosh(p[K.P_AIW])  # growing and decaying waves cancel the displacement at the exit
            p[K.P_DIRECT] = 1.0 / p[K.P_G0]
            p[K.P_XI_A] = math.exp(-2.0 * math.pi * XI_LEAK_HZ / fs)
        delta_d = g.dipole_factor * 4.0 / math.pi * math.sqrt(2.0 * g.h_m * wj)
        self.delta_d_m = delta_d
        p[K.P_SRC] = rho * delta_d * g.width_m * bj / sm
        p[K.P_SIGN] = 1.0
        p[K.P_LOSS] = rho / (2.0 * g.vortex_alpha ** 2 * sm * sm)
        p[K.P_NOISE] = g.turbulence_coefficient * 0.5 * rho
        a = 1.0 - math.exp(-2.0 * math.pi * g.noise_corner_hz / self.acoustic_rate_hz)  # runs at the output rate
        p[K.P_NOISE_A] = a
        p[K.P_NOISE_G] = math.sqrt((2.0 - a) / a)  # unit variance after the one-pole
        # windway (two-way coupling): inertance rho*lc/(h*bw) of the channel's air on the core velocity
        # (Q = S_eff*Uj, so rho*lc*Cd*dUj/dt = the pressure difference), friction of the unsteady flow
        # R_v = 12 mu lc/(h^3 bw) (laminar slit, the low-frequency limit of the oscillating flow's
        # resistance) above the viscous diffusion time (h/2)^2/nu, and the window pressure acting back
        lc, cd = g.channel_length_m, g.discharge_coefficient
        mu = air_viscosity(self.temperature_k)
        self.windway_inertance = rho * lc / (g.h_m * g.width_m)  # Pa s^2/m^3
        self.windway_resistance = 12.0 * mu * lc / (g.h_m ** 3 * g.width_m)  # Pa s/m^3
        self.windway_viscous_time_s = (0.5 * g.h_m) ** 2 * rho / mu
        p[K.P_INERT] = 0.0 if lc == 0.0 else 1.0 / (fs * rho * lc * cd)
        p[K.P_WW_RV] = self.windway_resistance * p[K.P_SEFF]
        p[K.P_WW_LPA] = 1.0 - math.exp(-1.0 / (fs * self.windway_viscous_time_s))
        p[K.P_WW_BACK] = 1.0 if self.windway_back_action else 0.0
        s_bore = math.pi * fg.bore_diameter_m ** 2 / 4.0
        zc = rho * self.c / s_bore
        p[K.P_ZC] = zc
        p[K.P_NMODES] = len(fg.modes)
        for n, m in enumerate(fg.modes):
            w = 2.0 * math.pi * m.f
            cc = w / math.tan(w / (2.0 * fs))
            a0 = cc * cc + w * cc / m.Q + w * w
            b0 = m.A * cc / a0
            base = K.P_MODE0 + K.MODE_STRIDE * n
            p[base] = b0
            p[base + 1] = (2.0 * w * w - 2.0 * cc * cc) / a0
            p[base + 2] = (cc * cc - w * cc / m.Q + w * w) / a0
            p[base + 3] = zc * math.sin((n + 1) * math.pi * fg.mic_position) * fs / w
        p[K.P_BSUM] = sum(p[K.P_MODE0 + K.MODE_STRIDE * n] for n in range(len(fg.modes)))
        self.jet_taps = None
        if g.jet_model == "stability":
            from .jet_response import TAP_START, design_taps

            # the first tap (in b/Uj) spans the 2 + B-spline samples the loop needs at pm_max_pa
            uj_max = math.sqrt(2.0 * self.pm_max_pa / rho)
            need = (2.0 + p[K.P_BLSRC]) * uj_max / (bj * fs)
            start = max(TAP_START, math.ceil(2.0 * need * 1.001) / 2.0)
            s_k, w_k, quality = design_taps(round(wj / bj, 6), start=start, receptivity=g.receptivity)
            if len(s_k) > K.MAX_JFIR:
                raise ParameterError("W_m", g.W_m, f"a flue-labium distance whose jet needs <= {K.MAX_JFIR} taps")
            if quality["max_error_db"] > MAX_JET_FIT_ERROR_DB and start == TAP_START:
                # the highest pressure does not set the first tap: the jet is too wide for its length
                from .parameter_table import RANGES

                r = RANGES["half_width_over_h"]
                raise ParameterError("jet.half_width_over_h", g.half_width_over_h,
                                     f"a narrower jet (physical range {r.lo:g}-{r.hi:g}): with "
                                     f"L/b = {wj / bj:.2f} (L = {wj * 1e3:.2f} mm from the flue exit to the labium, "
                                     f"b = {bj * 1e3:.3f} mm) the jet's response cannot be realised from its first "
                                     f"tap at {start:g} b/Uj (error {quality['max_error_db']:.1f} dB > "
                                     f"{MAX_JET_FIT_ERROR_DB:g} dB)")
            if quality["max_error_db"] > MAX_JET_FIT_ERROR_DB:
                raise ParameterError("pm_max_pa", self.pm_max_pa,
                                     f"a lower value or a higher acoustic rate: the jet's response cannot be "
                                     f"realised from its first tap at {start:g} b/Uj (error "
                                     f"{quality['max_error_db']:.1f} dB > {MAX_JET_FIT_ERROR_DB:g} dB)")
            self.jet_taps = {"s": s_k, "w": w_k, **quality}
            p[K.P_JFIR_N] = len(s_k)
            p[K.P_JFIR_C] = bj * fs
            p[K.P_JFIR0:K.P_JFIR0 + 2 * len(s_k):2] = s_k
            p[K.P_JFIR0 + 1:K.P_JFIR0 + 2 * len(s_k):2] = w_k
            p[K.P_G0] = 1.0
            p[K.P_GEXP] = 0.0
            p[K.P_DIRECT] = 1.0  # Fletcher: eta = xi(t) - [J * xi](t), J from both waves (jet_response.response)
        # jet velocity at pm_min: below it the delay is clamped
        p[K.P_UJ_MIN] = math.sqrt(2.0 * self.pm_min_pa / rho)
        return p

    def _check_rate(self):
        fs_out = self.acoustic_rate_hz
        src = self.fingering.source
        for i, m in enumerate(self.fingering.modes):
            if m.f >= 0.4 * fs_out:
                raise ParameterError("acoustic_rate_hz", fs_out,
                                     f">= {m.f / 0.4:.0f} Hz for mode {i + 1} at {m.f} Hz of {src}")
        fs = self.internal_rate_hz
        uj_max = math.sqrt(2.0 * self.pm_max_pa / self.rho)
        if self.jet_taps is not None:  # the jet FIR's first and last taps bound the delays
            bj = self.params[K.P_BJ]
            d_min = self.jet_taps["s"][0] * bj / uj_max * fs
            d_max = self.jet_taps["s"][-1] * bj / self.params[K.P_UJ_MIN] * fs
            d_need = 2.0 + self.params[K.P_BLSRC]
            if d_min < d_need:
                raise ParameterError("acoustic_rate_hz", fs_out, f">= {d_need * fs_out / d_min:.0f} Hz so that the "
                                     f"jet's first tap at pm_max_pa = {self.pm_max_pa} Pa spans {d_need:.0f} samples")
            if d_max > K.MAX_DELAY:
                raise ParameterError("pm_min_pa", self.pm_min_pa,
                                     f"a value giving a jet delay <= {K.MAX_DELAY} samples at {fs:.0f} Hz")
            return
        d_min = self.jet_length_m / (self.geometry.kappa * uj_max) * fs
        d_need = 2.0 + self.params[K.P_BLSRC]  # the B-spline's delay is read off the convective delay
        if d_min < d_need:
            raise ParameterError("acoustic_rate_hz", fs_out,
                                 f">= {d_need * fs_out / d_min:.0f} Hz so that the jet delay at pm_max_pa = "
                                 f"{self.pm_max_pa} Pa spans {d_need:.0f} samples")
        d_max = self.jet_length_m / (self.geometry.kappa * self.params[K.P_UJ_MIN]) * fs
        if d_max > K.MAX_DELAY:
            raise ParameterError("pm_min_pa", self.pm_min_pa,
                                 f"a value giving a jet delay <= {K.MAX_DELAY} samples at {fs:.0f} Hz")
        wc_max = max(self.params[K.P_WG_COEF], self.params[K.P_WA_COEF]) * uj_max
        if wc_max / (2.0 * math.pi) > 0.45 * fs:
            raise ParameterError("acoustic_rate_hz", fs_out,
                                 f"> {wc_max / (2 * math.pi) / 0.45 / self.oversampling:.0f} Hz for the jet "
                                 "filter at pm_max_pa")

    def reset(self, seed=None):
        """Zero the state (pipe at rest, no jet) and reseed the noise generator."""
        if seed is not None:
            self.seed = int(seed)
        self.state = np.zeros(K.N_STATE)
        self.rng = _rng.new_state(self.seed)

    # ---- running ------------------------------------------------------------
    def step(self, pm_pa: float):
        """Advance one acoustic sample; returns ``(flow_m3s, p_acoustic_pa)``."""
        return recorder_step(self.params, self.state, self.rng, float(pm_pa))

    def drive(self, pm_array):
        """Run a block of mouth pressures at the acoustic rate; returns ``(p_ac, flow)``."""
        pm = np.ascontiguousarray(pm_array, dtype=np.float64)
        return drive(self.params, self.state, self.rng, pm)

    # ---- derived quantities ---------------------------------------------------
    @property
    def W_m(self) -> float:
        return self.geometry.W_m

    @property
    def f1_hz(self) -> float:
        return self.fingering.modes[0].f

    @property
    def mode_frequencies_hz(self) -> list[float]:
        return [m.f for m in self.fingering.modes]

    @property
    def flue_area_m2(self) -> float:
        """Effective flue area S = Cd * h * bw (m^2)."""
        return self.params[K.P_SEFF]

    @property
    def alpha(self) -> float:
        """alpha of the quasi-static flow alpha*sqrt(Pm), alpha = S*sqrt(2/rho)."""
        return self.flue_area_m2 * math.sqrt(2.0 / self.rho)

    def static_flow(self, pm_pa):
        """Quasi-static mouth flow alpha*sqrt(Pm) (m^3/s); array or scalar."""
        pm = np.asarray(pm_pa, dtype=float)
        q = self.alpha * np.sign(pm) * np.sqrt(np.abs(pm))
        return float(q) if q.ndim == 0 else q

    def jet_velocity(self, pm_pa):
        """Bernoulli jet velocity sqrt(2 Pm / rho) (m/s)."""
        return np.sqrt(2.0 * np.maximum(np.asarray(pm_pa, dtype=float), 0.0) / self.rho)

    def theta(self, pm_pa):
        """Dimensionless jet velocity Uj/(f1 W) of the paper (figs. 18-19)."""
        return self.jet_velocity(pm_pa) / (self.f1_hz * self.W_m)

    def pm_for_theta(self, theta):
        """Mouth pressure (Pa) giving the dimensionless jet velocity ``theta``."""
        uj = np.asarray(theta, dtype=float) * self.f1_hz * self.W_m
        return 0.5 * self.rho * uj * uj

    def metadata(self) -> dict:
        g = self.geometry
        return {
            "model": "jet-drive recorder (artmouth.instruments)",
            "fingering": self.fingering.name,
            "fingering_file": self.fingering.source,
            "geometry": g.name,
            "geometry_file": g.source,
            "f1_hz": self.f1_hz,
            "mode_frequencies_hz": self.mode_frequencies_hz,
            "modes_from": str(self.fingering.provenance.get("kind", "fingering file")),
            "W_m": g.W_m,
            "jet_model": g.jet_model,
            "chamfer_m": g.chamfer_m,
            "jet_length_m": self.jet_length_m,
            "rho_kg_m3": self.rho,
            "flue_height_m": g.h_m,
            "flue_width_m": g.width_m,
            "flue_channel_length_m": g.channel_length_m,
            "windway": "dynamic" if self.params[K.P_INERT] > 0.0 else "quasi-static",
            "windway_back_action": bool(self.params[K.P_WW_BACK]) and self.params[K.P_INERT] > 0.0,
            "windway_inertance_pa_s2_m3": self.windway_inertance,
            "windway_resistance_pa_s_m3": self.windway_resistance,
            "discharge_coefficient": g.discharge_coefficient,
            "flue_area_m2": self.flue_area_m2,
            "alpha_m3_s_pa05": self.alpha,
            "acoustic_rate_hz": self.acoustic_rate_hz,
            "oversampling": self.oversampling,
            "band_limited_source": self.band_limited,
            "internal_rate_hz": self.internal_rate_hz,
            "microphone_delay_s": self.decimation_delay_s,
            "seed": self.seed,
        }


def _replace(geo: Geometry, key: str, value: float) -> Geometry:
    d = dict(geo.__dict__)
    d[key] = value
    return Geometry(**d)
