"""(a) The firmware's C control law (host build) equals numba's controller_step bit for bit.

Inputs are recorded from SimulatedRig runs of the paper's experiments (measured pressure,
target, per period); both implementations replay them from the same initial state.
"""

from __future__ import annotations

import numpy as np
import pytest
from fw_helpers import FULL, LAW_CASES, bits, record, reference

from artmouth.kernels import loop as K
from artmouth.regulate import law as L

DAC_LSB = 20.0 / 2**16


def _excitation(name, n):
    if name != "open-loop-excitation":
        return None
    rng = np.random.default_rng(11)
    return np.repeat(rng.uniform(-0.5, 1.5, n // 50 + 1), 50)[:n]  # a random staircase, as for identification


#: the law alone: the interlock's governor lowers the law's clamp period by period, which a replay of the law
#: with its packed parameters cannot know; the whole period (governor included) is held to the kernel bit for bit
#: by test_safety_equality and, in QEMU, by test_pil_qemu, test_protocol_engine and test_board_stream
NO_INTERLOCKS = {"safety": {"interlocks": False}}


@pytest.fixture(scope="module", params=sorted(LAW_CASES))
def case(request):
    rig, settings, target, start = LAW_CASES[request.param]
    n = target.n_samples(25_000.0)
    return request.param, record(rig.with_overrides(NO_INTERLOCKS), settings, target, start_pa=start,
                                 excitation=_excitation(request.param, n))


def test_reference_replay_is_the_kernel(case):
    """Sanity of the reference: the numba replay, clamped and quantised like the kernel, gives the rig's commands."""
    name, r = case
    u, _ = reference(r["cp"], r["cs"], r["target_pa"], r["measured_pa"], r["excitation_v"])
    q = r["q"]
    cmd = np.minimum(u, r["ceiling_v"])  # the flow-limit clamp
    cmd = np.floor(np.clip(cmd, -q[K.Q_DAC_RANGE], q[K.Q_DAC_RANGE]) * (1.0 / q[K.Q_DAC_LSB]) + 0.5) * q[K.Q_DAC_LSB]
    assert np.array_equal(bits(cmd), bits(r["command_v"])), name


@pytest.mark.host_cc
def test_c_law_equals_numba(case, hostlib, record_property):
    name, r = case
    u_ref, s_ref = reference(r["cp"], r["cs"], r["target_pa"], r["measured_pa"], r["excitation_v"])
    law = hostlib.HostLaw(r["cp"], r["cs"])
    u_c, s_c = law.run(r["target_pa"], r["measured_pa"], r["excitation_v"], record_state=True)
    diff_lsb = float(np.max(np.abs(u_c - u_ref)) / DAC_LSB)
    record_property("max_command_diff_lsb", diff_lsb)
    print(f"{name}: {len(u_c)} periods, max |command diff| = {diff_lsb:.3g} LSB")
    assert diff_lsb < 1.0
    # bit for bit: every command and every state variable after every period
    assert np.array_equal(bits(u_c), bits(u_ref)), (
        f"{name}: first differing period {np.argmax(bits(u_c) != bits(u_ref))}")
    assert np.array_equal(bits(s_c), bits(s_ref)), f"{name}: state differs"


def test_cases_cover_the_start_up_hold():
    """The replayed cases take both start-up branches: a step from rest holds K_hat >= K0 (S_K_HOLD set at the
    first period, released when the error first changes sign); an equilibrium start or a ramp from 0 never holds."""
    held, never = [], []
    for name in ("step-10pa-adaptive", "step-3kpa-adaptive", "step-500pa-pole-compensating-dither",
                 "hold-500pa-adaptive-dither", "ramp-0-3kpa-adaptive-dither"):
        rig, settings, target, start = LAW_CASES[name]
        r = record(rig.with_overrides(NO_INTERLOCKS), settings, target, start_pa=start)
        _, s = reference(r["cp"], r["cs"], r["target_pa"], r["measured_pa"], r["excitation_v"])
        hold = s[:, L.S_K_HOLD]
        (held if hold[0] == 1.0 else never).append(name)
        if hold[0] == 1.0:
            k = int(np.argmax(hold == 0.0))
            assert 0 < k and np.all(hold[k:] == 0.0), name  # released once, for good
            assert np.all(s[:k, L.S_K_RAW] >= s[0, L.S_K_RAW]), name  # held >= K0 until then
            if r["cp"][L.P_NOTCH_ON] == 0.0:  # (with the notch the law sees the filtered reading)
                assert r["measured_pa"][k] >= r["target_pa"][k], name  # released where the reading reached the target
        else:
            assert np.all(hold == 0.0), name
    assert held == ["step-10pa-adaptive", "step-3kpa-adaptive", "step-500pa-pole-compensating-dither"]
    assert never == ["hold-500pa-adaptive-dither", "ramp-0-3kpa-adaptive-dither"]


@pytest.mark.host_cc
def test_c_initial_state_equals_python(hostlib):
    from artmouth.regulate import controller_preset

    for name in ("fixed", "adaptive", "adaptive-dither", "pole-compensating"):
        p = L.pack_controller(controller_preset(name), 40e-6, v0=0.9, k_ref=2.0, k_floor=0.05, tau_per_k=0.01,
                              u_min=-0.5, u_max=7.0)
        s_py = L.initial_controller_state(p)
        s_c = hostlib.HostLaw(p).state
        assert np.array_equal(bits(s_c), bits(s_py)), name


@pytest.mark.host_cc
def test_quantise_equals_kernel(hostlib):
    rng = np.random.default_rng(3)
    lsb = 20.0 / 2**16
    for x in np.concatenate([rng.uniform(-12, 12, 2000), [10.0, -10.0, 0.0, lsb / 2, -lsb / 2, 9.99999]]):
        assert hostlib.quantise(float(x), lsb, 10.0) == K._quantise(float(x), lsb, 10.0)


@pytest.mark.host_cc
def test_a_one_ulp_change_is_detected(hostlib):
    """The comparison can fail: one ulp on kp changes the C commands bit-wise (the test above would fail)."""
    r = record(FULL, LAW_CASES["step-3kpa-fixed"][1], LAW_CASES["step-3kpa-fixed"][2])
    u_ref, _ = reference(r["cp"], r["cs"], r["target_pa"], r["measured_pa"], r["excitation_v"])
    p = r["cp"].copy()
    p[L.P_KP] = np.nextafter(p[L.P_KP], np.inf)
    u_c = hostlib.HostLaw(p, r["cs"]).run(r["target_pa"], r["measured_pa"], r["excitation_v"])
    assert not np.array_equal(bits(u_c), bits(u_ref))


@pytest.mark.host_cc
def test_prime_notch_equals_python(hostlib):
    from artmouth.regulate import controller_preset

    lib = hostlib.load()
    import ctypes as C

    lib.am_host_law_prime_notch.restype = None
    lib.am_host_law_prime_notch.argtypes = [np.ctypeslib.ndpointer(np.float64), np.ctypeslib.ndpointer(np.float64),
                                            C.c_double]
    p = L.pack_controller(controller_preset("adaptive-dither"), 40e-6, v0=0.9, k_ref=2.0, k_floor=0.05,
                          tau_per_k=0.01)
    assert p[L.P_NOTCH_ON] == 1.0
    for pm in (0.0, 499.84741210937, 3000.0):
        s_py = L.initial_controller_state(p)
        L.prime_notch(p, s_py, pm)
        s_c = hostlib.HostLaw(p).state
        lib.am_host_law_prime_notch(p, s_c, pm)
        assert np.array_equal(bits(s_c), bits(s_py))


def test_numba_reference_has_no_fused_multiply_add():
    """The reference side of the bit-exact comparison does not contract a*b+c either (numba, fastmath off)."""
    import numba

    fresh = numba.njit(L.controller_step.py_func)  # compiled here: a cache-loaded dispatcher has no assembly
    p, s = np.zeros(L.N_PARAMS), np.zeros(L.N_STATE)
    fresh(p, s, 0.0, 0.0, 0.0)
    asm = "\n".join(fresh.inspect_asm().values())
    assert "mulsd" in asm or "vmulsd" in asm  # it is the float64 code
    for fused in ("vfmadd", "vfmsub", "vfnmadd", "vfnmsub"):
        assert fused not in asm
