"""The report's figures and statistics: every regime change labelled without overlaps in the compare report's
two-column layout, the spectrogram over its Pm/theta panel, statistics without the fail-safe tail."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import report_helpers as rh
from matplotlib.backends.backend_agg import FigureCanvasAgg

from artmouth.io import open_run
from artmouth.report import compare, load_runs
from artmouth.report import figures as F
from artmouth.report.html import build_html
from artmouth.report.loaded_run import SKIP_START_S, run_spans


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """Two synthetic runs of three up/down cycles each: every threshold crossed three times at nearly the
    same theta, labels a fixed stagger would pile up."""
    d = tmp_path_factory.mktemp("cycles")
    return load_runs([rh.write_synthetic_run(d / "chamfered.mcap", up=10.6, down=8.6, n_cycles=3, duration_s=24.0,
                                             seed=4),
                      rh.write_synthetic_run(d / "straight.mcap", up=8.9, down=8.4, geometry="straight", n_cycles=3,
                                             duration_s=24.0, seed=5)])


def _boxes(ax):
    return [t.get_window_extent() for t in ax.texts]


def test_two_column_transition_figure_labels_every_change_without_overlap(pair):
    fig = F.transition_figure(pair)
    FigureCanvasAgg(fig).draw()
    grid = np.array(fig.axes).reshape(2, 2)  # rows up/down, one column per run
    for k, run in enumerate(pair):
        for row, direction in enumerate(("up", "down")):
            ax = grid[row][k]
            texts = [t.get_text() for t in ax.texts]
            for tr in run.result.to_dict()["transitions"]:
                if tr["direction"] != direction:
                    continue
                name = {(0, 1): "onset", (1, 0): "offset"}.get((tr["from_regime"], tr["to_regime"]),
                                                               f"{tr['from_regime']}\u2192{tr['to_regime']}")
                assert any(t.startswith(f"{name} \u03b8={tr['theta']:.2f}") for t in texts), (run.label, tr)
            boxes = _boxes(ax)
            assert len(boxes) >= 6 and not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def test_two_column_spectrogram_shares_time_with_its_blowing_panel(pair):
    fig = F.spectrogram_figure(pair)
    FigureCanvasAgg(fig).draw()
    spec_axes = [ax for ax in fig.axes if ax.get_yscale() == "log"]
    pm_axes = [ax for ax in fig.axes if ax.get_ylabel() == "Pm (Pa)"]
    assert len(spec_axes) == len(pm_axes) == 2
    assert not spec_axes[0].get_shared_x_axes().joined(spec_axes[0], spec_axes[1])  # one time axis per run
    for s, p, run in zip(spec_axes, pm_axes, pair, strict=True):
        assert s.get_shared_x_axes().joined(s, p) and run.label in s.get_title()
        boxes = _boxes(s)
        assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def test_run_spans_from_events():
    ev = pd.DataFrame({"t_s": [0.2, 1.2, 1.2, 121.2, 121.3],
                       "kind": ["segment_start", "segment_end", "segment_start", "segment_end", "fail_safe"],
                       "index": [0, 0, 1, 1, np.nan]})
    meta = {"protocol": {"trajectory": [{"type": "ramp", "from_pa": 0.0, "to_pa": 10.0},
                                        {"type": "up_down_ramp"}]}}
    assert run_spans(ev, meta, 0.2, 121.1) == (("start ramp", 0.0, pytest.approx(1.0)),
                                               ("fail-safe tail", pytest.approx(121.0), 121.1))
    held = {"protocol": {"trajectory": [{"type": "hold", "pressure_pa": 10.0}, {"type": "up_down_ramp"}]}}
    assert run_spans(ev, held, 0.2, 121.1) == (("fail-safe tail", pytest.approx(121.0), 121.1),)
    assert run_spans(None, meta, 0.0, 10.0) == ()


@pytest.fixture(scope="module")
def real_runs(short_real_pair):
    return load_runs([short_real_pair[0], short_real_pair[0]])  # the same run twice: a width difference of 0


def test_statistics_leave_out_the_fail_safe_tail(short_real_pair, real_runs):
    """The tracking error's window ends at the run's last segment end; its max |error| is the one measured
    independently over that window, smaller than the one the fail-safe tail (target 0 Pa) would give."""
    run = open_run(short_real_pair[0])
    ev = run.events()
    end = float(ev.loc[ev["kind"] == "segment_end", "t_s"].max())
    ct = run.control_arrays(signals=["pm_measured_pa", "target_pa"])
    t, err = ct["t_s"] - ct["t_s"][0], ct["pm_measured_pa"] - ct["target_pa"]
    inside = (t >= SKIP_START_S - 1e-9) & (t < end - 1e-9)
    q = real_runs[0].regulation
    assert q.window_s[0] == pytest.approx(SKIP_START_S) and q.window_s[1] == pytest.approx(end, abs=2e-4)
    assert q.max_abs_error_pa == pytest.approx(float(np.max(np.abs(err[inside]))))
    assert q.rms_error_pa == pytest.approx(float(np.sqrt(np.mean(err[inside] ** 2))), rel=1e-6)
    with_tail = float(np.max(np.abs(err[t >= SKIP_START_S])))
    assert with_tail > q.max_abs_error_pa  # the tail would have set the maximum
    assert real_runs[0].spans[-1][0] == "fail-safe tail"


def test_report_states_its_windows_and_warnings_quote_the_tables(real_runs):
    cmp = compare(real_runs)
    a, b = cmp.runs
    q = a.run.regulation
    html = build_html(cmp)
    assert f"tracking error over {q.window_s[0]:.2f}-{q.window_s[1]:.2f} s" in html
    assert "fail-safe tail" in html
    warn = next(w for w in cmp.warnings if "theta scatter from the regulation" in w)
    # the numbers the tables show: the regulation table's theta scatter (4 digits), the widths (3 digits)
    assert f"{a.run.regulation.max_theta_jitter:.4f}" in html and f"{a.run.regulation.max_theta_jitter:.4f}" in warn
    w = a.regime_change.width
    assert f"{w:.3f} &plusmn;" in html and f"({w:.3f} - {w:.3f} = 0.000;" in warn
    assert cmp.to_dict()["runs"][0]["windows"].startswith(f"{a.label}: tracking error over")


def test_regulation_figure_shows_the_maximum_the_table_quotes(real_runs):
    fig = F.regulation_figure(real_runs[:1])
    err_ax = fig.axes[1]
    q = real_runs[0].regulation
    mark = next(line for line in err_ax.lines if line.get_gid() == "max-error")
    assert abs(mark.get_ydata()[0]) == pytest.approx(q.max_abs_error_pa)
    assert q.window_s[0] <= mark.get_xdata()[0] <= q.window_s[1]
    lo, hi = err_ax.get_ylim()
    assert hi > q.max_abs_error_pa and lo < -q.max_abs_error_pa  # the axis does not hide it
    assert any(f"max |error| {q.max_abs_error_pa:.2f} Pa" in t.get_text() for t in err_ax.texts)
