"""(d) Processor-in-the-loop: the Cortex-M7 firmware in QEMU mps2-an500, in lockstep with the host.

The host replays recorded measured pressures one frame per control period; the firmware's
commands (computed by arm-none-eabi-gcc code on the emulated fpv5-d16 FPU) must equal the host
library's and the simulated rig's, bit for bit. Skipped, with what to install, when
arm-none-eabi-gcc, newlib or qemu-system-arm is missing.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from fw_helpers import LAW_CASES, bits, record, safety_params_from_rig

from artmouth.firmware import wire as W

N = 3000  # periods per case (0.12 s of control; ~1-2 s over QEMU's UART)


@pytest.fixture(scope="module", params=["ramp-0-3kpa-adaptive-dither",
                                        pytest.param("step-10pa-fixed", marks=pytest.mark.slow),
                                        pytest.param("step-3kpa-pole-compensating", marks=pytest.mark.slow)])
def rec(request):
    rig, s, t, start = LAW_CASES[request.param]
    r = record(rig, s, t, start_pa=start)
    r["sp"] = safety_params_from_rig(r["q"])
    r["name"] = request.param
    return r


def _run_pil(transport, rec, n, window=1):
    from artmouth.firmware.pil import FirmwareLink, PilController

    with transport as t:
        link = FirmwareLink(t, timeout_s=30.0)
        pil = PilController(link, rec["cp"], rec["sp"], law_state=rec["cs"])
        t0 = time.perf_counter()
        out = pil.run_block(rec["target_pa"][:n], rec["measured_pa"][:n], ceiling_v=rec["ceiling_v"][:n],
                            window=window)
        rate = n / (time.perf_counter() - t0)
        state = link.get_state()
        pil.stop()
    return pil, out, state, rate


@pytest.mark.host_cc
@pytest.mark.qemu
def test_pil_uart_lockstep_equals_host_lib(pil_elf, rec, hostlib):
    from artmouth.firmware.qemu import QemuUart

    pil, out, state, rate = _run_pil(QemuUart(pil_elf, cpu=0), rec, N)
    print(f"{rec['name']}: {N} lockstep periods over UART at {rate:.0f} steps/s")
    assert pil.banner.board == "mps2-an500"
    c = hostlib.HostControl(rec["cp"], rec["sp"])
    c.set_law_state(rec["cs"])
    ref = c.run(rec["target_pa"][:N], rec["measured_pa"][:N], ceiling_v=rec["ceiling_v"][:N])
    diff_lsb = np.max(np.abs(out["command_v"] - ref["command_v"])) / (20.0 / 2**16)
    assert diff_lsb < 1.0
    assert np.array_equal(bits(out["command_v"]), bits(ref["command_v"])), \
        f"first differing period {np.argmax(bits(out['command_v']) != bits(ref['command_v']))}"
    assert np.array_equal(bits(out["k_hat"]), bits(ref["k_hat"])) and np.array_equal(bits(out["ki"]), bits(ref["ki"]))
    assert np.array_equal(bits(out["command_v"]), bits(rec["command_v"][:N]))  # = the kernel's DAC codes
    assert np.array_equal(bits(state["law"]), bits(c.state()["law"])) and state["index"] == N
    assert np.all(out["status"] & W.ST_RUNNING) and not np.any(out["status"] & W.ST_SEQ_GAP)


@pytest.mark.host_cc
@pytest.mark.qemu
@pytest.mark.slow
def test_pil_uart_pipelined_window(pil_elf, hostlib):
    """Replay with 8 frames in flight gives the same commands (and is faster)."""
    from artmouth.firmware.qemu import QemuUart

    rig, s, t, _ = LAW_CASES["step-3kpa-adaptive"]
    r = record(rig, s, t)
    r["sp"] = safety_params_from_rig(r["q"])
    _, out, _, rate = _run_pil(QemuUart(pil_elf, cpu=0), r, N, window=8)
    print(f"pipelined x8: {rate:.0f} steps/s")
    assert np.array_equal(bits(out["command_v"]), bits(r["command_v"][:N]))


@pytest.mark.qemu
def test_pil_closed_loop_on_a_plant(pil_elf):
    """The firmware closes a loop on a first-order plant stepped by the host (the Rig shape)."""
    from artmouth.firmware.pil import FirmwareLink, PilController
    from artmouth.firmware.qemu import QemuUart
    from artmouth.regulate import controller_preset
    from artmouth.regulate import law as L

    p = L.pack_controller(controller_preset("fixed"), 40e-6, v0=1.0, k_ref=1.0, k_floor=0.05, tau_per_k=0.01)
    sp = W.pack_safety(enabled=1, p_max_pa=4000, rate_max_pa_s=5e5, lead_s=0.6e-3, a_p=0.18, a_r=0.077,
                       a_rs=0.004, rate_hz=25e3, stuck_n=2500, stuck_v=0.5, sens_fs_pa=5000, sens_lsb_pa=0.15,
                       noise_expected=0, safe_cmd_v=-10, ctrl_umax_v=10, dac_lsb_v=20 / 2**16, dac_range_v=10,
                       link_timeout=0, gov_omega_lo=1357.2, gov_omega_hi=1658.8, gov_xi_lo=0.21, gov_xi_hi=0.39,
                       play_min_v=0.0, play_max_v=0.0, gov_initial_v=0.0)
    pm = [0.0]

    def plant(k, u):  # Pm' = (K (u - V0) - Pm) / tau, K = 1 kPa/V, tau = 5 ms
        if u == u:  # not the NaN before the first command
            pm[0] += 40e-6 / 5e-3 * (1000.0 * max(u - 1.0, 0.0) - pm[0])
        return pm[0] + 1e-3 * (k % 7)  # a little "noise": never a stuck reading

    with QemuUart(pil_elf, cpu=0) as t:
        pil = PilController(FirmwareLink(t, timeout_s=30.0), p, sp)
        out = pil.run_block(np.full(2500, 500.0), plant, ceiling_v=10.0)
        pil.stop()
    assert abs(np.mean(out["measured_pa"][-500:]) - 500.0) < 5.0


@pytest.mark.host_cc
@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.slow
def test_pil_link_watchdog_in_qemu(pil_elf, hostlib):
    """No frame for link_timeout periods (SysTick time, 0.5 s): the firmware reports "link lost" and fails safe."""
    from artmouth.firmware.pil import FirmwareLink, PilController
    from artmouth.firmware.qemu import QemuUart

    rig, s, t, _ = LAW_CASES["step-3kpa-fixed"]
    r = record(rig, s, t)
    sp = safety_params_from_rig(r["q"], link_timeout=12_500)  # 0.5 s: no false trip on a loaded machine
    with QemuUart(pil_elf, cpu=0) as tr:
        link = FirmwareLink(tr, timeout_s=30.0)
        pil = PilController(link, r["cp"], sp, law_state=r["cs"])
        assert pil.run_block(r["target_pa"][:10], r["measured_pa"][:10], ceiling_v=r["ceiling_v"][1])["fault"][-1] == 0
        time.sleep(2.0)
        hb = link.heartbeat()
        assert hb["fault"] == W.FAULT_LINK_LOST and hb["status"] & W.ST_LINK_LOST
        assert link.async_errors and link.async_errors[0][0] == W.E_LINK_LOST
        rep = link.exchange(3000.0, 100.0, 0.0, r["ceiling_v"][1])
        assert rep.command_v == -10.0 and rep.fault == W.FAULT_LINK_LOST


@pytest.mark.qemu
def test_qemu_is_gone_after_close(pil_elf):
    import os

    from artmouth.firmware.qemu import QemuUart

    q = QemuUart(pil_elf, cpu=0)
    pid = q.proc.pid
    q.close()
    assert q.proc.poll() is not None
    with pytest.raises(ProcessLookupError):
        os.killpg(pid, 0)


@pytest.mark.host_cc
@pytest.mark.qemu
@pytest.mark.slow
def test_pil_semihosting_a_whole_ramp(hostlib):
    """Over semihosting (two host FIFOs) lockstep is ~15x faster: the whole 3 s ramp (75 000 periods)."""
    from fw_helpers import skip_unless

    skip_unless("pil-sh")
    from artmouth.firmware import build as fwbuild
    from artmouth.firmware.qemu import QemuSemihosting

    elf = fwbuild.build("pil-sh")
    rig, s, t, _ = LAW_CASES["ramp-0-3kpa-adaptive-dither"]
    r = record(rig, s, t)
    r["sp"] = safety_params_from_rig(r["q"])
    n = len(r["target_pa"])
    pil, out, state, rate = _run_pil(QemuSemihosting(elf, cpu=0), r, n)
    print(f"semihosting: {n} lockstep periods at {rate:.0f} steps/s")
    assert pil.banner.board == "mps2-an500-sh"
    assert np.array_equal(bits(out["command_v"]), bits(r["command_v"]))
    assert state["index"] == n


# ---------------------------------------------------------------- closed loop on the simulated plant
def _kernel():
    from artmouth.kernels import loop as K

    return K


def closed_loop_on_the_rig(step, preset="adaptive", target_pa=3000.0, n=5000, seed=3):
    """The firmware closes the loop on a SimulatedRig (no sensor noise), one period at a time.

    The rig runs open loop with zero feed-forward, so the command it applies is exactly the one
    passed as its excitation: the firmware's. The reading of each period is the quantised true
    pressure, which the host computes before the period (noise off) and the rig then measures too.
    ``step(target, measured, ceiling) -> command`` is the firmware (QEMU or the host library).
    Returns the rig's record and that of the same rig closing the loop itself.
    """
    from fw_helpers import CLEAN

    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import SimulatedRig

    K = _kernel()
    settings = controller_preset(preset)
    ref = SimulatedRig(CLEAN, seed=seed)
    ref.configure(resolve_settings(settings, ref.model))
    cp, cs, x0 = ref._cp.copy(), ref._cs.copy(), ref._x.copy()
    target = np.full(n, target_pa)
    a = ref.run_block(target).control

    rig = SimulatedRig(CLEAN, seed=seed)
    rig.configure(resolve_settings(controller_preset("open-loop", feedforward_static_v=0.0), rig.model))
    rig._x[:] = x0  # the same plant at rest as the reference (armature settled at the initial command)
    q = rig._q
    meas, cmd = np.empty(n), np.empty(n)
    for k in range(n):
        m = K._quantise(rig._x[K.X_PM], q[K.Q_SENS_LSB], q[K.Q_SENS_FS])
        u = step(target[k], m, rig._x[K.X_CMD_CEIL])
        b = rig.run_block(target[k:k + 1], np.array([u])).control
        meas[k], cmd[k] = b["pm_measured_pa"][0], b["command_v"][0]
        assert meas[k] == m
    return {"cp": cp, "cs": cs, "q": q, "ref": a, "measured": meas, "command": cmd, "rig": rig}


@pytest.mark.host_cc
def test_host_lib_closes_the_loop_like_the_rig(hostlib):
    """Sanity of the harness with the host library as the firmware: the rig's own closed loop, bit for bit."""
    from fw_helpers import safety_params_from_rig

    box = {}

    def step(t, m, c):
        return box["c"].run(np.array([t]), np.array([m]), ceiling_v=c)["command_v"][0]

    def make(cp, cs, q):
        box["c"] = hostlib.HostControl(cp, safety_params_from_rig(q))
        box["c"].set_law_state(cs)

    from fw_helpers import CLEAN

    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import SimulatedRig

    pre = SimulatedRig(CLEAN, seed=3)
    pre.configure(resolve_settings(controller_preset("adaptive"), pre.model))
    make(pre._cp.copy(), pre._cs.copy(), pre._q)
    r = closed_loop_on_the_rig(step, n=3000)
    assert np.array_equal(bits(r["command"]), bits(r["ref"]["command_v"]))
    assert np.array_equal(bits(r["measured"]), bits(r["ref"]["pm_measured_pa"]))


@pytest.mark.qemu
@pytest.mark.parametrize("transport,n", [("semihosting", 5000), ("uart", 1500)])
def test_qemu_firmware_closes_the_loop_on_the_simulated_plant(transport, n):
    """The Cortex-M7 firmware in QEMU regulates the simulated rig in lockstep (a 3 kPa step, adaptive PI):
    the pressure and every DAC command equal those of the rig's own closed loop, bit for bit."""
    from fw_helpers import safety_params_from_rig, skip_unless

    skip_unless("pil-sh" if transport == "semihosting" else "pil")
    from fw_helpers import CLEAN

    from artmouth.firmware import build as fwbuild
    from artmouth.firmware.pil import FirmwareLink, PilController
    from artmouth.firmware.qemu import QemuSemihosting, QemuUart
    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import SimulatedRig

    pre = SimulatedRig(CLEAN, seed=3)
    pre.configure(resolve_settings(controller_preset("adaptive"), pre.model))
    make = (lambda: QemuSemihosting(fwbuild.build("pil-sh"), cpu=0)) if transport == "semihosting" else \
        (lambda: QemuUart(fwbuild.build("pil"), cpu=0))
    with make() as t:
        link = FirmwareLink(t, timeout_s=30.0)
        PilController(link, pre._cp.copy(), safety_params_from_rig(pre._q), law_state=pre._cs.copy())
        t0 = time.perf_counter()
        r = closed_loop_on_the_rig(lambda tg, m, c: link.exchange(tg, m, 0.0, c).command_v, n=n)
        rate = n / (time.perf_counter() - t0)
        link.stop()
    print(f"closed loop, firmware in QEMU ({transport}) + simulated plant: {rate:.0f} periods/s")
    assert np.array_equal(bits(r["command"]), bits(r["ref"]["command_v"]))
    assert np.array_equal(bits(r["measured"]), bits(r["ref"]["pm_measured_pa"]))
    assert np.max(r["measured"]) > 2500.0  # and it did regulate towards the 3 kPa target
