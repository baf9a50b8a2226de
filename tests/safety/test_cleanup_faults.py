"""A rig that fails in the clean-up (issue 27 item 4): the closing log is asked for again or its absence stated,
and a link lost there makes the run aborted, naming it; the valve ends in its fail-safe state either way."""

import numpy as np
import pytest

from artmouth.engine import Collector, run
from artmouth.engine.interrupts import StopFlag
from artmouth.errors import ArtmouthError
from artmouth.protocol.loader import load_protocol_text
from artmouth.protocol.plan import make_plan
from artmouth.rig import SimulatedRig

TEXT = ("version: 1\ninstrument: {model: recorder, acoustic: false}\ncontroller: {type: adaptive}\n"
        "trajectory:\n  - {type: ramp, from_pa: 0, to_pa: 200, duration_s: 0.2}\n"
        "safety: {max_pressure_pa: 1000}\nseed: 3\n")


class LinkRig(SimulatedRig):
    """A simulated rig with a link that fails ``failures`` times once the valve was commanded closed, and reports
    the loss in its valve state (as the firmware rigs do)."""

    def __init__(self, params, failures: int, **kw):
        super().__init__(params, **kw)
        self.failures = failures
        self.closed_at: int | None = None
        self.lost: str | None = None

    def close_valve(self) -> None:
        super().close_valve()
        self.closed_at = self._index

    def run_block(self, target_pa, excitation_v=None):
        if self.closed_at is not None and self.failures > 0:
            self.failures -= 1
            self.lost = "no frame from the firmware within 2 s"
            raise ArtmouthError(f"link to the firmware lost: {self.lost}")
        return super().run_block(target_pa, excitation_v)

    def valve_state(self) -> dict:
        return {**super().valve_state(), "link": {"link_lost": self.lost}}


def _run(failures: int):
    plan = make_plan(load_protocol_text(TEXT, "cleanup").protocol)
    rig = LinkRig(plan.rig, failures, seed=3)
    keep = Collector(closing=True)
    result = run(plan, rig, [keep], stop=StopFlag())
    return result, keep


def test_a_link_that_fails_once_in_the_closing_log_keeps_the_log_and_aborts_naming_it():
    result, keep = _run(1)
    assert result.status == "aborted" and "link lost during clean-up" in result.reason
    assert keep.stopped.end_s - keep.stopped.duration_s == pytest.approx(0.1, abs=1e-4)  # the closing log is there
    kinds = [e["kind"] for e in keep.events]
    assert "link" in kinds and "closing_log_missing" not in kinds
    fs = [e for e in keep.events if e["kind"] == "fail_safe"][-1]
    assert fs["closed"] and keep.blocks[-1].control["command_v"][-1] == -10.0


def test_a_closing_log_that_cannot_be_had_is_stated():
    result, keep = _run(2)
    assert result.status == "aborted" and "the closing log is missing" in result.reason
    assert "link lost during clean-up" in result.reason
    assert any(e["kind"] == "closing_log_missing" for e in keep.events)
    assert keep.stopped.end_s == keep.stopped.duration_s


def test_a_clean_end_is_complete():
    result, keep = _run(0)
    assert result.status == "complete" and result.reason == ""
    assert not any(e["kind"] in ("link", "closing_log_missing") for e in keep.events)
    assert np.all(keep.blocks[-1].control["command_v"][-100:] == -10.0)
