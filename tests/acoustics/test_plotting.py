"""Plotting takes result objects, draws on a given axes, never uses pyplot."""

import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

from artmouth.acoustics import analyze, plotting


def test_plots_on_given_axes_and_save(synth, tmp_path):
    r = analyze(synth.ramp(synth.Truth(whistles=[(3.0, 3.9, 1, -25, "up")]), duration_s=16))
    fig = Figure()
    axes = fig.subplots(1, 3)
    assert plotting.plot_transition_diagram(r, ax=axes[0]) is axes[0]
    assert plotting.plot_spectrogram(r, ax=axes[1]) is axes[1]
    assert plotting.plot_pressure(r.recording, ax=axes[2]) is axes[2]
    labels = [t.get_text() for t in axes[0].texts]
    assert (any("whistle m1" in s for s in labels) and any("1\u21922" in s for s in labels)
            and any(s.startswith("onset ") for s in labels))
    assert len(axes[2].lines) == 2  # measured and target
    paths = plotting.save_figures(r, tmp_path / "f")
    assert all(p.stat().st_size > 1000 for p in paths)
    assert "matplotlib.pyplot" not in sys.modules or not __import__("matplotlib.pyplot").pyplot.get_fignums()


def test_transition_diagram_reads_at_a_glance(synth, tmp_path):
    """Up and down on their own panels, one colour per mode named by the caption,
    threshold labels that do not overlap, whistle islands marked, >= 1600 px PNG and SVG."""
    from matplotlib.colors import to_hex

    truth = synth.Truth(onset_up=5.0, up_12=10.6, down_21=8.6, offset_down=4.6,
                        whistles=[(3.0, 3.9, 1, -25, "up")])
    r = analyze(synth.ramp(truth, duration_s=16))
    up, down = plotting.transition_diagram(r)
    fig = up.figure
    fig.canvas.draw()
    for ax, d in ((up, "up"), (down, "down")):
        assert plotting.DIRECTION_TITLES[d] in ax.get_title(loc="left")
        colours = [to_hex(line.get_color()) for line in ax.lines
                   if line.get_marker() == "o" and not line.get_label().startswith("_")]
        assert colours == [to_hex(c) for c in plotting.MODE_COLOURS[:2]] + [to_hex("0.55")]
        texts = [t for t in ax.texts if "\u03b8=" in t.get_text()]
        assert len(texts) == 2  # onset and 1->2 going up; 2->1 and offset going down
        boxes = [t.get_window_extent() for t in texts]
        assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    assert any("whistle m1" in t.get_text() for t in up.texts)
    assert not any("whistle" in t.get_text() for t in down.texts)
    assert [t.get_text().split()[0] for t in up.texts if "\u03b8=" in t.get_text()] == ["onset", "1\u21922"]
    assert [t.get_text().split()[0] for t in down.texts if "\u03b8=" in t.get_text()] == ["offset", "2\u21921"]
    caption = plotting.transition_caption()
    assert "1 (blue)" in caption and "2 (orange)" in caption and "upper panel" in caption
    assert plotting.MODE_COLOURS[:2] == ("tab:blue", "tab:orange")
    paths = plotting.save_figures(r, tmp_path / "f")
    from matplotlib.image import imread

    assert imread(paths[0]).shape[1] >= 1600
    fig.savefig(tmp_path / "t.svg")
    assert (tmp_path / "t.svg").read_text().lstrip().startswith("<?xml")




def _draw(fig):
    """Render ``fig`` with Agg (a bare Figure's canvas does not draw its artists)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()


def _label_boxes(ax):
    return [t.get_window_extent() for t in ax.texts]


def _no_box_intersects(boxes):
    return not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def _labels_of_changes(result, axes):
    """Each regime change of the analysis JSON against the label texts of its direction's panel."""
    texts = {d: [t.get_text() for t in ax.texts] for d, ax in zip(("up", "down"), axes, strict=True)}
    missing = []
    for tr in result.to_dict()["transitions"]:
        name = {(0, 1): "onset", (1, 0): "offset"}.get((tr["from_regime"], tr["to_regime"]),
                                                       f"{tr['from_regime']}\u2192{tr['to_regime']}")
        want = f"{name} \u03b8={tr['theta']:.2f}"
        if not any(t.startswith(want) for t in texts[tr["direction"]]):
            missing.append(want)
    return missing


@pytest.fixture(scope="module")
def three_cycles():
    """Three up/down cycles: 12 regime changes, each threshold crossed three times at nearly the same theta
    (labels that a fixed stagger would pile up), and a whistle island on each up sweep."""
    from acoustics_synthetic import Truth, ramp_recording

    truth = Truth(onset_up=5.0, up_12=10.6, down_21=8.6, offset_down=4.6, whistles=[(3.0, 3.9, 1, -25, "up")])
    return analyze(ramp_recording(truth, duration_s=36, n_cycles=3))


@pytest.mark.parametrize("size", [(8.0, 7.0), (3.6, 5.0)])
def test_every_regime_change_has_a_label_and_no_two_labels_intersect(three_cycles, size):
    r = three_cycles
    assert len(r.transitions) == 12
    fig = Figure(figsize=size, layout="constrained")
    axes = plotting.transition_diagram(r, list(fig.subplots(2, 1, sharex=True, sharey=True)))
    _draw(fig)
    assert _labels_of_changes(r, axes) == []
    for ax in axes:
        boxes = _label_boxes(ax)
        assert len(boxes) >= 6 and _no_box_intersects(boxes)
        inside = ax.get_window_extent()
        assert all(b.x0 >= inside.x0 - 1 and b.x1 <= inside.x1 + 1 for b in boxes)  # none leaves the axes
        legend = ax.get_legend().get_window_extent()
        assert not any(b.overlaps(legend) for b in boxes)
    # the layout follows the figure: redrawn wider, still none intersects
    fig.set_size_inches(size[0] * 2, size[1])
    _draw(fig)
    assert all(_no_box_intersects(_label_boxes(ax)) for ax in axes)


def test_every_regime_present_gets_a_curve(synth):
    """A regime that appears only in a regime change (here 3, grafted on) still gets its mode's curve."""
    from dataclasses import replace

    from acoustics_synthetic import Truth

    r = analyze(synth.ramp(Truth(), duration_s=16))
    assert plotting.present_regimes(r) == (1, 2)
    tr = r.transitions[1]
    r3 = replace(r, transitions=[*r.transitions, replace(tr, from_regime=2, to_regime=3, theta=tr.theta + 1.0)])
    assert plotting.present_regimes(r3) == (1, 2, 3)
    ax = plotting.plot_transition_diagram(r3, direction=tr.direction)
    assert {line.get_label() for line in ax.lines} >= {"mode 1", "mode 2", "mode 3"}
    assert "3 (green)" in plotting.transition_caption(plotting.present_regimes(r3))
    # a change on a sweep that is neither up nor down is labelled in the up panel, named by its sweep
    held = replace(r, transitions=[*r.transitions, replace(tr, direction="hold", theta=7.0)])
    texts = [t.get_text() for t in plotting.plot_transition_diagram(held, direction="up").texts]
    assert any(t.endswith("(hold)") for t in texts)


def test_left_out_stretches_are_grey_and_named(synth):
    """Attacks, releases and the given spans are drawn grey and out of the mode curves; a regime change inside
    a span is grey and says so."""
    from acoustics_synthetic import Truth
    from matplotlib.colors import to_hex

    r = analyze(synth.ramp(Truth(), duration_s=16))
    onset = next(tr for tr in r.transitions if tr.from_regime == 0)
    spans = [("start ramp", 0.0, onset.time_s + 0.3)]
    ax = plotting.plot_transition_diagram(r, direction="up", spans=spans)
    grey = [line for line in ax.lines if line.get_gid() == "excluded"]
    assert len(grey) == 1 and to_hex(grey[0].get_color()) == to_hex(plotting.EXCLUDED_COLOUR)
    out = plotting.excluded_frames(r, r.amplitudes.t_s, spans)
    theta_out = set(np.asarray(r.amplitude_jet.theta)[out & (r.frame_directions(r.amplitudes.t_s) == "up")])
    mode1 = next(line for line in ax.lines if line.get_label() == "mode 1")
    assert theta_out and not theta_out & set(mode1.get_xdata())
    label = next(t for t in ax.texts if t.get_text().startswith("onset"))
    assert label.get_text().endswith("(start ramp)") and to_hex(label.get_color()) == to_hex(plotting.EXCLUDED_COLOUR)
    assert plotting.in_spans(np.array([0.0, onset.time_s, 15.0]), spans).tolist() == [True, True, False]


def test_spectrogram_reads_pitch_combination_marks_and_blowing(synth):
    """Fig. 20's contracts: bins of f1/200 on a log-frequency axis, >= 60 dB of colour, cyan marks at both
    edges at f2 +- f1 of the pipe modes, every regime change a dashed line, a Pm/theta panel sharing the time
    axis, a title naming the run."""
    from acoustics_synthetic import Truth
    from matplotlib.collections import QuadMesh

    r = analyze(synth.ramp(Truth(), duration_s=16))
    spec_ax, pm_ax = plotting.spectrogram_panels(r, title="run ramp_X")
    fig = spec_ax.figure
    assert fig.get_suptitle() == "run ramp_X"
    assert spec_ax.get_yscale() == "log"
    mesh = next(c for c in spec_ax.collections if isinstance(c, QuadMesh))
    lo, hi = mesh.get_clim()
    assert hi - lo >= 60
    f_edges = np.unique(np.asarray(mesh.get_coordinates())[:, 0, 1])
    assert np.median(np.diff(f_edges)) <= r.recording.f1_hz / 150
    f1, f2 = r.modes_hz[:2]
    marks = sorted(round(float(line.get_ydata()[0]), 6) for line in spec_ax.lines if line.get_gid() == "combination")
    assert marks == sorted(2 * [round(float(f2 - f1), 6)] + 2 * [round(float(f2 + f1), 6)])
    ylo, yhi = spec_ax.get_ylim()
    assert ylo < min(f1, f2 - f1) and yhi > f2 + f1
    changes = [line.get_xdata()[0] for line in spec_ax.lines if line.get_gid() == "regime-change"]
    assert sorted(changes) == pytest.approx(sorted(tr.time_s for tr in r.transitions))
    assert spec_ax.get_shared_x_axes().joined(spec_ax, pm_ax)
    assert pm_ax.get_ylabel() == "Pm (Pa)" and any("\u03b8" in a.get_ylabel() for a in fig.axes)
    _draw(fig)
    assert _no_box_intersects(_label_boxes(spec_ax))


def test_display_spectrogram_resolves_a_partial():
    """A 400 Hz tone: in the display spectrogram the line's -60 dB width is under 25 Hz; in the detection
    spectrogram (16 periods) it is over 100 Hz, the band the issue complained of."""
    from artmouth.acoustics.spectrogram import display_spectrogram, spectrogram

    fs, f = 20_000.0, 400.0
    x = np.sin(2 * np.pi * f * np.arange(int(4 * fs)) / fs)

    def width(s):
        level = s.level_db().mean(axis=0)
        above = s.f_hz[level > level.max() - 60]
        return above.max() - above.min()

    fine = display_spectrogram(x, fs, f, 2000.0)
    assert fine.df_hz <= f / 190 and width(fine) < 25
    assert width(spectrogram(x, fs, f, 2000.0)) > 100
