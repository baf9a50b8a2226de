"""The recorder kernel's ``params`` and ``state`` arrays: every slot named once, with its unit.

Slots ``P_*`` of ``params`` and ``S_*`` of ``state`` (float64 arrays) are declared here with their
descriptions (:func:`artmouth.kernels.layout.slot_count`); :mod:`artmouth.kernels.recorder` (the compiled
sample step) reads them as compile-time constants and re-exports them, so ``K.P_FS`` with
``from artmouth.kernels import recorder as K`` keeps working.
"""

from __future__ import annotations

from artmouth.kernels.layout import slot_count

# ---- params layout ---------------------------------------------------------
N_SCALAR_PARAMS = slot_count("P_", [
    ('FS', 'acoustic sample rate (Hz)'),
    ('DT', '1/fs (s)'),
    ('RHO', 'air density (kg/m^3)'),
    ('W', "jet's free length L: flue exit (chamfers' upstream edge) to labium (m)"),
    ('H', 'flue exit height h (m)'),
    ('BJ', 'jet half-width b of the tanh profile (m)'),
    ('SEFF', 'effective flue area Cd*h*bw (m^2)'),
    ('INV_SM', '1/(window area W*bw) (1/m^2)'),
    ('KAPPA', 'convection velocity ratio cp/Uj'),
    ('G0', 'low-Strouhal amplification exp(alpha_i W)'),
    ('WG_COEF', 'growth low-pass corner wg = P_WG_COEF*Uj (rad/m) = St_g/b'),
    ('QG', 'quality factor of the growth low-pass'),
    ('Y0', 'labium offset y0 (m)'),
    ('SRC', 'rho*delta_d*bw*b/Sm (kg/m^3 * m) ; dp_src = P_SRC*Uj*dtanh/dt'),
    ('SIGN', 'sign of the jet-drive loop (+1/-1), see recorder.py'),
    ('LOSS', 'rho/(2 alpha_v^2 Sm^2): dp_l = -P_LOSS*Q|Q|'),
    ('NOISE', 'c_n*rho/2 : dp_n = P_NOISE*Uj^2*n'),
    ('NOISE_A', 'one-pole low-pass coefficient of the noise (0..1)'),
    ('NOISE_G', 'gain normalising the low-passed noise to unit variance'),
    ('INERT', 'dt/(rho*lc*Cd): windway inertance rho*lc/(h*bw) on the core velocity (0: quasi-static Bernoulli)'),
    ('UJ_MIN', 'jet velocity below which the delay is clamped (m/s)'),
    ('ZC', 'characteristic impedance rho*c/S of the bore (Pa s/m^3)'),
    ('NMODES', 'number of resonator modes'),
    ('WA_COEF', 'dispersion all-pass corner wa = P_WA_COEF*Uj (rad/m) = St_a/b (0: off)'),
    ('QA', 'quality factor of the dispersion biquad'),
    ('RZ', 'zero/pole corner ratio of the dispersion biquad (1: all-pass)'),
    ('WL_COEF', 'low-Strouhal high-pass corner wl = P_WL_COEF*Uj (rad/m) = St_l/b (0: off)'),
    ('INV_BJ', '1/b (1/m)'),
    ('AIW', 'spatial growth alpha_i*W at the reference jet velocity'),
    ('GEXP', 'exponent q of alpha_i(Uj) = alpha_i,ref*(Uj/U_ref)**q (0: constant growth)'),
    ('GUREF', 'reference jet velocity U_ref of the growth law (m/s)'),
    ('BSUM', 'sum of the modal direct feed-throughs b0_n'),
    ('OS', 'oversampling factor M: sub-steps per output sample (internal rate M*fs_out)'),
    ('NTAPS', 'length of the decimation FIR (taps at the internal rate)'),
    ('BLSRC', 'delay (samples) of the band-limited source spreading (2: cubic B-spline; 0: plain difference)'),
    ('WW_RV', 'viscous friction of the unsteady windway flow R_v*S_eff (Pa per m/s), R_v = 12 mu lc/(h^3 bw)'),
    ('WW_LPA', 'one-pole coefficient of the core velocity followed by the steady profile (viscous time (h/2)^2/nu)'),
    ('WW_BACK', 'back-action of the window pressure on the windway (1: on, 0: off)'),
    ('JFIR_N', 'taps of the jet response from linear stability (0: the filter chain instead)'),
    ('JFIR_C', 'b * internal rate (m/s): tap k is delayed by s_k * P_JFIR_C / Uj samples'),
    ('RECEPT', "receptivity: 0 Verge's eta = G0 (h/Uj) v(t - tau); "
               "1 Fletcher's eta = xi(t) - C xi(t - tau), xi = int v dt"),
    ('XI_A', 'leak of the acoustic-displacement integrator xi (one-pole coefficient, corner XI_LEAK_HZ)'),
    ('DIRECT', "Fletcher: 1/C = 1/cosh(alpha_i W), the jet's direct following of the acoustic displacement"),
])
# <slots P_> generated from the declaration above by python -m artmouth.kernels.layout
P_FS = 0
P_DT = 1
P_RHO = 2
P_W = 3
P_H = 4
P_BJ = 5
P_SEFF = 6
P_INV_SM = 7
P_KAPPA = 8
P_G0 = 9
P_WG_COEF = 10
P_QG = 11
P_Y0 = 12
P_SRC = 13
P_SIGN = 14
P_LOSS = 15
P_NOISE = 16
P_NOISE_A = 17
P_NOISE_G = 18
P_INERT = 19
P_UJ_MIN = 20
P_ZC = 21
P_NMODES = 22
P_WA_COEF = 23
P_QA = 24
P_RZ = 25
P_WL_COEF = 26
P_INV_BJ = 27
P_AIW = 28
P_GEXP = 29
P_GUREF = 30
P_BSUM = 31
P_OS = 32
P_NTAPS = 33
P_BLSRC = 34
P_WW_RV = 35
P_WW_LPA = 36
P_WW_BACK = 37
P_JFIR_N = 38
P_JFIR_C = 39
P_RECEPT = 40
P_XI_A = 41
P_DIRECT = 42
# </slots P_>
P_MODE0 = N_SCALAR_PARAMS  # first per-mode record
MODE_STRIDE = 4     # per mode: b0, a1, a2, microphone gain (Pa per m^3/s of flow step)

MAX_MODES = 16
P_TAPS0 = P_MODE0 + MODE_STRIDE * MAX_MODES  # decimation FIR taps
MAX_TAPS = 256
MAX_JFIR = 64  # taps of the jet's convective-time FIR (instruments/jet_response.py)
P_JFIR0 = P_TAPS0 + MAX_TAPS  # per tap: s_k (convective delay in b/Uj), w_k (weight)
N_PARAMS = P_JFIR0 + 2 * MAX_JFIR

# ---- state layout ----------------------------------------------------------
N_SCALAR_STATE = slot_count("S_", [
    ('UJ', 'jet velocity (m/s)'),
    ('WIDX', 'ring-buffer write index'),
    ('TANH', 'previous tanh((eta - y0)/b)'),
    ('JF1', 'jet filter DF2T state 1'),
    ('JF2', 'jet filter DF2T state 2'),
    ('NOISE', 'low-passed noise state'),
    ('QPREV', 'acoustic flow of the previous sample (m^3/s)'),
    ('DP', 'total window pressure difference of the previous sample (Pa)'),
    ('ETA', 'jet deflection at the labium of the previous sample (m)'),
    ('JF3', 'all-pass DF2T state 1'),
    ('JF4', 'all-pass DF2T state 2'),
    ('HPX', 'high-pass previous input'),
    ('HPY', 'high-pass previous output'),
    ('UJC', 'jet velocity of the cached coefficients (m/s); -1: none'),
    ('C_LB0', 'cached coefficients: growth low-pass b0, a1, a2'),
    ('C_LA1', ''),
    ('C_LA2', ''),
    ('C_HB', 'high-pass gain and pole'),
    ('C_HA', ''),
    ('C_N0', 'dispersion biquad numerator n0, n1, n2 and denominator a1, a2'),
    ('C_N1', ''),
    ('C_N2', ''),
    ('C_DA1', ''),
    ('C_DA2', ''),
    ('C_DELAY', 'convective delay (samples, relative to the newest entry)'),
    ('C_EGAIN', 'jet gain G0*h/Uj of the cached coefficients (s)'),
    ('HSUM', "sum of the modal states s1_n (next sample's free response)"),
    ('DIDX', 'decimation ring-buffer write index'),
    ('DPN', 'c_n*rho/2 * low-passed unit noise of the current output sample (held over its sub-steps)'),
    ('Z', 'previous z = (eta - y0)/b'),
    ('ACCI', 'index of the current sample in the source accumulator'),
    ('ACC', 'source accumulator: 4 consecutive slots (Pa)'),
    ('ACC_1', ''),
    ('ACC_2', ''),
    ('ACC_3', ''),
    ('UJLP', 'core velocity low-passed at the viscous diffusion time across the channel (m/s)'),
    ('XI', "acoustic displacement xi = int v dt in the window (m), Fletcher's receptivity"),
    ('G', 'G(z) = z tanh z - log cosh z at the previous z (the antiderivative of the source centroid)'),
    ('JT_OK', '1 when the jet taps\' offsets and weights (S_JT) are those of the cached Uj'),
])
# <slots S_> generated from the declaration above by python -m artmouth.kernels.layout
S_UJ = 0
S_WIDX = 1
S_TANH = 2
S_JF1 = 3
S_JF2 = 4
S_NOISE = 5
S_QPREV = 6
S_DP = 7
S_ETA = 8
S_JF3 = 9
S_JF4 = 10
S_HPX = 11
S_HPY = 12
S_UJC = 13
S_C_LB0 = 14
S_C_LA1 = 15
S_C_LA2 = 16
S_C_HB = 17
S_C_HA = 18
S_C_N0 = 19
S_C_N1 = 20
S_C_N2 = 21
S_C_DA1 = 22
S_C_DA2 = 23
S_C_DELAY = 24
S_C_EGAIN = 25
S_HSUM = 26
S_DIDX = 27
S_DPN = 28
S_Z = 29
S_ACCI = 30
S_ACC = 31
S_ACC_1 = 32
S_ACC_2 = 33
S_ACC_3 = 34
S_UJLP = 35
S_XI = 36
S_G = 37
S_JT_OK = 38
# </slots S_>
S_MODE0 = N_SCALAR_STATE  # per mode: s1, s2, y_prev
UJ_REL_TOL = 1e-4   # relative change of Uj that triggers a coefficient update
SMODE_STRIDE = 3
NBUF = 8192         # ring buffer length (power of two)
S_BUF = S_MODE0 + SMODE_STRIDE * MAX_MODES
S_DEC = S_BUF + NBUF  # decimation ring buffer (microphone pressure at the internal rate), stored twice
NDEC = MAX_TAPS       # its length (power of two); slot i + NDEC mirrors slot i (contiguous FIR window)
DEC_MASK = NDEC - 1
S_JT = S_DEC + 2 * NDEC  # per jet tap: buffer offset i_k, weights w_k (1 - f_k), w_k f_k (cached with Uj)
N_STATE = S_JT + 3 * MAX_JFIR
BUF_MASK = NBUF - 1
MAX_DELAY = NBUF - 4  # largest usable delay (samples)
