"""Rigs declare what they can do, and the engine checks the declaration, never an attribute.

Every rig class of the package (``artmouth/rig``, ``artmouth/firmware``) implements, itself, every
member of :class:`~artmouth.rig.interface.Rig` and of each capability protocol it declares
(:data:`~artmouth.rig.interface.CAPABILITIES`), with the protocol's parameters, and declares every
capability it has. The engine refuses a plan that needs a capability the rig lacks before anything
starts; the registry of targets makes the rigs; :class:`~artmouth.io.reader.Run` and
:class:`~artmouth.engine.memory_log.MemoryRun` implement one declared :class:`RecordedRun`.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import threading
from typing import cast

import numpy as np
import pytest

import artmouth.firmware
import artmouth.rig
from artmouth.engine import core
from artmouth.engine.memory_log import MemoryRun
from artmouth.errors import ParameterError
from artmouth.firmware.linked import LinkedRig
from artmouth.firmware.rig import PilRig
from artmouth.firmware.serial_rig import SerialRig
from artmouth.io.reader import Run
from artmouth.io.recorded import RecordedRun
from artmouth.rig import factory
from artmouth.rig.interface import CAPABILITIES, KeepsAlive, Presets, Rig, Stoppable
from artmouth.rig.simulated import SimulatedRig


def _rig_classes() -> list[type]:
    """Every class defined in the rig and firmware units that declares :class:`Rig`, or has all its methods."""
    rig_methods = [m for m in _members(Rig) if callable(getattr(Rig, m))]
    found: dict[str, type] = {}
    for pkg in (artmouth.rig, artmouth.firmware):
        for info in pkgutil.iter_modules(pkg.__path__, pkg.__name__ + "."):
            module = importlib.import_module(info.name)
            for _, cls in inspect.getmembers(module, inspect.isclass):
                if cls.__module__ == module.__name__ and not getattr(cls, "_is_protocol", False) and (
                        Rig in cls.__mro__ or all(callable(getattr(cls, m, None)) for m in rig_methods)):
                    found[f"{cls.__module__}.{cls.__qualname__}"] = cls
    return [found[k] for k in sorted(found)]


def _members(protocol: type) -> list[str]:
    """The members a protocol declares (its own and its protocol bases'), dunders aside."""
    names: set[str] = set()
    for base in protocol.__mro__:
        if getattr(base, "_is_protocol", False) and base is not object:
            names |= {n for n in vars(base) if not n.startswith("__") and not n.startswith("_abc")
                      and n not in ("_is_protocol", "_is_runtime_protocol")}
            names |= set(getattr(base, "__annotations__", {}))
    return sorted(names)


def _implementer(cls: type, name: str) -> type | None:
    """The class of ``cls``'s MRO that defines ``name`` (a protocol's stub does not count: None)."""
    for base in cls.__mro__:
        if name in vars(base) or name in getattr(base, "__annotations__", {}):
            return None if getattr(base, "_is_protocol", False) else base
    return None


def _declared(cls: type) -> set[type]:
    return {p for p in CAPABILITIES if p in cls.__mro__}


RIGS = _rig_classes()
CONCRETE = [c for c in RIGS if not inspect.isabstract(c)]


def test_the_rig_classes_are_found():
    assert {c.__name__ for c in RIGS} == {"SimulatedRig", "ReplayRig", "LinkedRig", "PilRig", "SerialRig"}


@pytest.mark.parametrize("cls", RIGS, ids=lambda c: c.__name__)
def test_every_rig_declares_the_interface(cls):
    assert Rig in cls.__mro__, f"{cls.__name__} has the Rig methods: declare Rig as its base"


@pytest.mark.parametrize("cls", CONCRETE, ids=lambda c: c.__name__)
def test_every_rig_implements_what_it_declares(cls):
    missing, mismatched = [], []
    for protocol in (Rig, *_declared(cls)):
        for name in _members(protocol):
            where = _implementer(cls, name)
            if where is None:
                missing.append(f"{protocol.__name__}.{name}")
                continue
            want, got = getattr(protocol, name), getattr(cls, name)
            if callable(want) and not isinstance(want, property):
                w = list(inspect.signature(want).parameters)
                g = list(inspect.signature(got).parameters)
                if g[:len(w)] != w or any(inspect.signature(got).parameters[p].default is inspect.Parameter.empty
                                          for p in g[len(w):]):
                    mismatched.append(f"{protocol.__name__}.{name}{tuple(w)} vs {where.__name__}{tuple(g)}")
            elif isinstance(want, property) and not isinstance(got, property):
                mismatched.append(f"{protocol.__name__}.{name} is a property, {where.__name__}.{name} is not")
    assert not missing, f"{cls.__name__} declares but does not implement {missing}"
    assert not mismatched, mismatched


@pytest.mark.parametrize("cls", CONCRETE, ids=lambda c: c.__name__)
def test_every_rig_declares_every_capability_it_has(cls):
    """A capability's methods without its declaration would pass the engine's ``isinstance`` unnoticed."""
    undeclared = [p.__name__ for p in CAPABILITIES if p not in cls.__mro__
                  and all(callable(getattr(cls, m, None)) for m in _members(p))]
    assert not undeclared, f"{cls.__name__} has {undeclared} without declaring them"


def test_what_each_rig_can_do():
    """The capability map, known answer: the simulated plant presets and takes faults (also under the PIL
    firmware); a board and QEMU stop cleanly; a replay does nothing beyond the interface."""
    assert {c.__name__: {p.__name__ for p in _declared(c)} for c in CONCRETE} == {
        "SimulatedRig": {"Presets", "InjectsFaults"},
        "ReplayRig": set(),
        "PilRig": {"Presets", "InjectsFaults", "Stoppable"},
        "SerialRig": {"Stoppable"},
    }
    assert issubclass(PilRig, LinkedRig) and issubclass(SerialRig, LinkedRig)


def test_a_stub_does_not_count_as_an_implementation():
    class Half(Rig, Presets):  # declares Presets, implements nothing of it
        pass

    assert _implementer(Half, "set_pressure") is None
    assert _implementer(SimulatedRig, "set_pressure") is SimulatedRig
    assert _implementer(PilRig, "stop") is LinkedRig


# ---------------------------------------------------------------- the engine checks the declarations
class BareRig(Rig):
    """A rig with the interface and nothing more: a simulated rig behind it, its capabilities hidden."""

    def __init__(self, plan):
        self._r = SimulatedRig(plan.rig, seed=0, model=plan.model, declared=plan.nominal_rig)

    @property
    def control_rate_hz(self) -> float:
        return self._r.control_rate_hz

    @property
    def max_pressure_pa(self) -> float:
        return self._r.max_pressure_pa

    def configure(self, controller) -> None:
        self._r.configure(controller)

    def run_block(self, target_pa, excitation_v=None):
        return self._r.run_block(target_pa, excitation_v)

    def finish(self):
        return self._r.finish()

    def warm_up(self) -> None:
        self._r.warm_up()

    def close_valve(self) -> None:
        self._r.close_valve()

    def valve_state(self) -> dict:
        return self._r.valve_state()

    def safety_status(self):
        return self._r.safety_status()

    def flow_limit_command_v(self):
        return self._r.flow_limit_command_v()

    def describe(self) -> dict:
        return self._r.describe()


def _plan(**kwargs):
    from artmouth.experiments.plans import protocol_for
    from artmouth.protocol.plan import make_plan
    from artmouth.protocol.schema import Protocol
    from artmouth.regulate import controller_preset
    from artmouth.regulate import targets as tg
    from artmouth.rig import RigParameters

    faults = kwargs.pop("faults", [])
    p = protocol_for(RigParameters(), controller_preset("adaptive"), tg.constant(100.0, 0.02), **kwargs)
    return make_plan(Protocol.model_validate({**p.model_dump(), "faults": faults}) if faults else p)


class Started(core.Subscriber):
    def __init__(self):
        self.started = False

    def start(self, doc) -> None:
        self.started = True


def test_a_start_at_equilibrium_needs_a_rig_that_presets():
    plan = _plan(equilibrium_pa=100.0)
    seen = Started()
    with pytest.raises(ParameterError, match="start.equilibrium_pa = 100.0 is invalid: allowed only on a simulated"):
        core.run(plan, BareRig(plan), [seen])
    assert not seen.started
    assert isinstance(SimulatedRig(), Presets) and not isinstance(BareRig(plan), Presets)
    assert core.run(plan, SimulatedRig(plan.rig, seed=0, model=plan.model), [seen]).status == "complete"


def test_injected_faults_need_a_rig_that_takes_them():
    plan = _plan(faults=[{"type": "stall", "at_s": 0.005, "duration_s": 0.01},
                         {"type": "leak", "at_s": 0.01, "duration_s": 0.005, "value": 1e-6}])
    seen = Started()
    with pytest.raises(ParameterError, match=r"faults\[1\].type = 'leak' is invalid: allowed only 'stall' on this "
                                             r"rig \(BareRig takes no injected faults"):
        core.run(plan, BareRig(plan), [seen])
    assert not seen.started, "refused before anything started"
    result = core.run(plan, SimulatedRig(plan.rig, seed=0, model=plan.model), [seen])
    assert result.status == "complete" and seen.started
    stall_only = _plan(faults=[{"type": "stall", "at_s": 0.005, "duration_s": 0.01}])
    assert core.run(stall_only, BareRig(stall_only)).status == "complete"  # a stall is the engine's own


class Holding(core.Subscriber):
    holds_start = True

    def __init__(self):
        self.calls = 0

    def hold_start(self, keep_alive, stop) -> None:
        for _ in range(3):
            keep_alive()
        self.calls += 1


class KeptAlive(BareRig, KeepsAlive):
    def __init__(self, plan):
        super().__init__(plan)
        self.kept = 0

    def keep_alive(self) -> None:
        self.kept += 1


def test_a_held_start_keeps_a_link_alive_where_the_rig_keeps_alive():
    plan = _plan()
    rig, hold = KeptAlive(plan), Holding()
    assert core.run(plan, rig, [hold]).status == "complete"
    assert hold.calls == 1 and rig.kept == 3
    bare, hold = BareRig(plan), Holding()
    assert core.run(plan, bare, [hold]).status == "complete" and hold.calls == 1  # a no-op keep-alive


class Stopped(BareRig, Stoppable):
    def __init__(self, plan):
        super().__init__(plan)
        self.stopped = 0

    def stop(self) -> None:
        self.stopped += 1


def test_the_runner_stops_a_rig_that_stops(monkeypatch):
    from artmouth import runner

    made: list[BareRig] = []

    def make(plan, seed, target="sim"):
        made.append(Stopped(plan) if target == "stops" else BareRig(plan))
        return made[-1]

    monkeypatch.setattr(runner, "make_rig", make)
    loaded = _loaded()
    for target in ("stops", "sim"):
        result = runner.run_protocol(loaded, target=target, record="memory")
        assert result.status == "complete" and isinstance(result.memory, RecordedRun)
    assert made[0].stopped == 1 and not isinstance(made[1], Stoppable)


def _loaded():
    """A 20 ms protocol, as the runner takes it."""
    from pathlib import Path

    from artmouth.protocol.loader import LoadedProtocol

    return LoadedProtocol("short", Path("short.yaml"), "", _plan().protocol)


# ---------------------------------------------------------------- the registry
def test_the_registry_lists_the_targets_as_before():
    import artmouth.firmware.targets  # noqa: F401  (what the runner imports: the firmware's targets)

    assert [t.name for t in factory.targets()][:4] == ["sim", "pil", "pil:uart", "serial:"]
    with pytest.raises(ParameterError, match=r"--target = 'qemu' is invalid: allowed one of sim, pil, pil:uart or "
                                             r"serial:PORT$"):
        factory.make_rig(_plan(), 0, "qemu")
    with pytest.raises(ParameterError, match=r"--target = 'serial:' is invalid: allowed serial:PORT"):
        factory.make_rig(_plan(), 0, "serial:")  # the serial factory's own check: no port is opened


def test_a_registered_target_is_made_with_or_without_the_instrument(monkeypatch):
    monkeypatch.setattr(factory, "_REGISTRY", dict(factory._REGISTRY))
    model = object()
    monkeypatch.setattr(factory, "seeded_copy", lambda *a, **k: model)  # the rig's copy of the plan's model
    got: list[tuple[str, object]] = []

    def make(plan, seed, target, instrument):
        got.append((target, instrument))
        return BareRig(plan)

    factory.register(factory.RigTarget("bench:", make, prefix=True, sounds=False, usage="bench:NAME"))
    factory.register(factory.RigTarget("sounding", make))
    plan = _plan()
    assert isinstance(factory.make_rig(plan, 0, "bench:a"), BareRig)
    assert isinstance(factory.make_rig(plan, 0, "sounding"), BareRig)
    assert got == [("bench:a", None), ("sounding", model)]
    assert factory.target_names().endswith(", sounding or serial:PORT or bench:NAME")


# ---------------------------------------------------------------- the linked-rig base
class FakeLink:
    def __init__(self, fail: bool = False):
        self.fail = fail
        self.sent: list[str] = []

    def get_state(self) -> dict:
        if self.fail:
            raise EOFError("no answer")
        return {"safety": [0.0] * 7 + [812.5], "fault_index": 2500}

    def stop(self) -> None:
        self.sent.append("STOP")
        if self.fail:
            raise OSError("gone")


class Linked(LinkedRig):
    """The base's shared part, on a fake link."""

    def __init__(self, link):
        super().__init__(SimulatedRig(seed=0), 0, link_timeout_s=0.25, reply_timeout_s=1.0)
        self.link = link
        self.closes = 0
        self.disconnected = 0

    def _send_stop(self) -> None:
        cast(FakeLink, self.link).stop()

    def _disconnect(self) -> None:
        self.disconnected += 1

    def _close_now(self) -> None:
        self._close_pending = False
        self.closes += 1

    def _transport_identity(self) -> dict:
        return {"transport": "fake"}


def test_the_linked_base_logs_a_lost_link_once_and_stops_whatever_happens():
    rig = Linked(FakeLink())
    assert rig._lose("CRC") == "CRC" and rig._lose("later") == "CRC"
    assert rig.log == ["link lost: CRC; the board's watchdog commands the fail-safe state within 0.25 s"]
    rig.stop()  # the link is lost: no STOP sent, the transport ended
    assert rig.link.sent == [] and rig.disconnected == 1
    failing = Linked(FakeLink(fail=True))
    failing.stop()  # a STOP that fails is swallowed: stop() never raises
    assert failing.link.sent == ["STOP"] and failing.disconnected == 1


def test_the_linked_base_records_a_fault_with_the_firmwares_state():
    rig = Linked(FakeLink())
    rig._record_fault(1, 2400)
    assert rig.safety_status() == rig.fault == {"code": 1, "reason": rig.fault["reason"], "t_s": 2500 / 25_000.0,
                                                "value": 812.5}
    assert rig.log[-1].startswith("firmware fault: ") and rig.log[-1].endswith(" at period 2500 (value 812.5)")
    unread = Linked(FakeLink(fail=True))
    unread._record_fault(99, 10)  # the state not read: the period reported, the value unknown; an unnamed code
    assert unread.fault["reason"] == "fault 99" and unread.fault["t_s"] == 10 / 25_000.0
    assert np.isnan(unread.fault["value"]) and unread.log[0] == "fault 99: state not read (no answer)"
    assert rig.firmware_identity() == {"transport": "fake"} and rig.control_rate_hz == rig.board_rate_hz == 25_000.0
    assert rig.max_pressure_pa == SimulatedRig(seed=0).max_pressure_pa and rig.controller is rig._sim.controller


def test_a_close_from_another_thread_waits_for_the_block():
    rig = Linked(FakeLink())
    with rig._lock:  # a block runs (the main thread holds the lock): the watchdog's close is left pending
        t = threading.Thread(target=rig.close_valve)
        t.start()
        t.join()
        assert rig._close_pending and rig.closes == 0
    rig.close_valve()  # the main thread: sent now
    assert rig.closes == 1 and not rig._close_pending
    rig.link = None
    rig.close_valve()  # no link: nothing to send, nothing pending
    assert rig.closes == 1 and not rig._close_pending


# ---------------------------------------------------------------- one declared run interface
def test_run_and_memory_run_implement_one_declared_interface():
    assert RecordedRun in Run.__mro__ and RecordedRun in MemoryRun.__mro__
    for name in _members(RecordedRun):
        for cls in (Run, MemoryRun):
            if name in ("metadata", "run_end"):
                continue  # instance attributes: set by __init__ (checked on instances below)
            assert _implementer(cls, name) is cls, f"{cls.__name__}.{name}"
            want, got = getattr(RecordedRun, name), getattr(cls, name)
            if isinstance(want, property):
                assert isinstance(got, property), f"{cls.__name__}.{name}"
            else:
                w, g = inspect.signature(want).parameters, inspect.signature(got).parameters
                assert [(p, w[p].default) for p in w] == [(p, g[p].default) for p in g], f"{cls.__name__}.{name}"


def test_a_run_file_and_its_memory_twin_are_recorded_runs(tmp_path):
    from artmouth import runner
    from artmouth.io import open_run

    loaded = _loaded()
    mem = runner.run_protocol(loaded, record="memory").memory
    f = open_run(runner.run_protocol(loaded, output=tmp_path / "r.mcap").output)
    for run in (mem, f):
        assert isinstance(run, RecordedRun) and run.status == "complete"
        assert run.metadata["seed"] == loaded.protocol.seed and run.run_end is not None
    assert mem.duration_s == pytest.approx(f.duration_s)

