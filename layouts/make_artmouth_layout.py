"""Writes layouts/artmouth.json, the Foxglove layout of a live run (`protocol run --live`)
or of a run file: pressure plot (target and measured), error plot, regime panel (live
regime as states, theta), event log. Built with the Foxglove SDK's layout types.

    /work/venv/bin/python layouts/make_artmouth_layout.py
"""

from pathlib import Path

import foxglove.layouts as fl


def layout() -> fl.Layout:
    def plot(title, series):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=v, label=label) for v, label in series],
            show_legend=True, legend_display="top", is_synced=True))

    pressure = plot("Mouth pressure (Pa)", [("/telemetry.target_pa", "target"),
                                             ("/telemetry.pm_measured_pa", "measured")])
    error = plot("Tracking error target - measured (Pa)", [("/telemetry.error_pa", "error")])
    command = plot("Command (V), K-hat (kPa/V)", [("/telemetry.command_v", "command"),
                                                   ("/telemetry.k_hat_kpa_per_v", "K-hat")])
    regime = fl.StateTransitionsPanel(title="Regime (pipe mode, 0 = silent)", config=fl.StateTransitionsConfig(
        paths=[fl.StateTransitionsSeries(value="/regime.regime", label="regime")], is_synced=True))
    theta = plot("theta = Uj/(f1 W)", [("/regime.theta", "theta")])
    events = fl.TablePanel(title="Events", config=fl.TableConfig(topic_path="/events"))
    transitions = fl.TablePanel(title="Regime changes (live)",
                                config=fl.TableConfig(topic_path="/regime/transitions"))

    def col(*items):
        return fl.SplitContainer(direction="column",
                                 items=[fl.SplitItem(proportion=p, content=c) for p, c in items])

    left = col((3, pressure), (2, error), (2, command))
    right = col((1, regime), (2, theta), (2, transitions), (2, events))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=left), fl.SplitItem(proportion=2, content=right)]))


if __name__ == "__main__":
    out = Path(__file__).with_name("artmouth.json")
    import json

    out.write_text(json.dumps(json.loads(layout().to_json()), indent=2) + "\n")
    print(f"wrote {out}")
