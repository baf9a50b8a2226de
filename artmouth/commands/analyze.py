"""``artmouth analyze``: the click command (registered by artmouth/cli.py).

Every user error prints one line ``error: ...`` on stderr and exits with code 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from artmouth.commands.oneline import OneLineCommand, fail
from artmouth.errors import ArtmouthError, InputFileError


def _modes(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        from artmouth.errors import ParameterError

        raise ParameterError("modes", text, "comma-separated frequencies in Hz") from None


def _num(v, fmt: str, missing: str = "n/a") -> str:
    """``v`` formatted, or ``missing`` when None (no Pm or no W: no theta)."""
    return missing if v is None else format(v, fmt)


def _summary(d: dict) -> str:
    th = d["theta_range"]
    lines = [f"{d['recording']['source']}: {d['recording']['duration_s']:.1f} s, "
             + (f"theta {th[0]:.2f}..{th[1]:.2f}, " if th[0] is not None else
                f"{d['recording'].get('mode', 'with_pressure').replace('_', ' ')}, no theta, ")
             + f"non-periodic fraction {d['nonperiodic_fraction']:.4f}"]
    for tr in d["transitions"]:
        lines.append(f"  {tr['direction']:>4} {tr['from_regime']}->{tr['to_regime']} "
                     f"theta {_num(tr['theta'], '.3f')} +- {_num(tr['theta_uncertainty'], '.3f')} "
                     f"Pm {_num(tr['pressure_pa'], '.1f')} Pa t {tr['time_s']:.2f} s")
    for h in d["hysteresis"]:
        if h["width"] is not None:
            lines.append(f"  hysteresis {h['from_regime']}<->{h['to_regime']}: up {h['theta_up']:.3f}"
                         f" down {h['theta_down']:.3f} width {h['width']:.3f}")
    for b in d.get("uncertainty_budgets", []):
        terms = "; ".join(f"{t['name']} {t['u']:.3f}" if t["u"] is not None else f"{t['name']} not estimated"
                          for t in b["terms"])
        lines.append(f"  budget {b['pair']} {b['quantity']} {b['value']:.3f} +- {b['combined_uncertainty']:.3f} "
                     f"({terms})")
    for w in d["whistle_tones"]:
        lines.append(f"  whistle tone mode {w['mode']} "
                     f"theta {_num(w['theta_min'], '.2f')}..{_num(w['theta_max'], '.2f')}"
                     f" {w['level_db_re_main']:.1f} dB re main")
    lines.append("  (regimes: 0 silent, n oscillating on pipe mode n; theta = Uj / (f1 W), +- one standard "
                 "uncertainty)")
    if d["recording"].get("calibration") == "uncalibrated":
        lines.append("  (microphone uncalibrated: levels in dB FS; calibrate with --mic-sensitivity-mv-pa and "
                     "--adc-full-scale-v, or --mic-calibrator and --calibrator-db)")
    return "\n".join(lines)


def _save_figures(result, figures: Path, force: bool, inputs) -> list[Path]:
    """Draw the figures aside (a temporary directory in ``figures``), then move them in: an existing
    figure is replaced only with --force, and a failure leaves the directory as it was."""
    import shutil
    import tempfile

    from artmouth.acoustics.plotting import save_figures
    from artmouth.outputs import check_output, commit

    try:
        figures.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".figures-", suffix=".partial", dir=figures))
    except OSError as e:
        raise InputFileError(f"cannot write --figures {str(figures)!r}: {e.strerror or e}") from None
    try:
        try:
            made = save_figures(result, tmp)
        except ArtmouthError as e:
            raise InputFileError(str(e).replace(str(tmp), str(figures))) from None
        targets = [figures / p.name for p in made]
        for t in targets:
            check_output(t, inputs=inputs, force=force, what="--figures")
        for p, t in zip(made, targets, strict=False):
            commit(p, t, force=force, label=f"--figures {str(t)!r}")
        return targets
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _channel(text: str | None):
    """A channel option: a name or an index (kept as text: the file decides), ``none`` for no channel."""
    if text is None:
        return None
    return None if text.strip().lower() == "none" else text


def calibration_from_options(o: dict, acoustic, rate_hz):
    """The :class:`artmouth.sources.front_door.Calibration` of the microphone and sensor options."""
    from artmouth.acoustics.calibration import pa_per_unit_from_sensitivity
    from artmouth.errors import ParameterError
    from artmouth.sources.front_door import Calibration, microphone_scale

    given = [k for k in ("acoustic_scale", "mic_sensitivity_mv_pa", "mic_calibrator") if o.get(k) is not None]
    if len(given) > 1:
        names = {"acoustic_scale": "--acoustic-scale", "mic_sensitivity_mv_pa": "--mic-sensitivity-mv-pa",
                 "mic_calibrator": "--mic-calibrator"}
        raise ParameterError(names[given[1]], o[given[1]], f"one microphone calibration, not with {names[given[0]]}")
    scale, note = None, ""
    if o.get("acoustic_scale") is not None:
        scale = float(o["acoustic_scale"])
        if not np.isfinite(scale) or scale == 0:
            raise ParameterError("--acoustic-scale", o["acoustic_scale"], "a finite non-zero number (Pa per unit)")
        note = f"--acoustic-scale {scale:g} Pa per unit"
    elif o.get("mic_sensitivity_mv_pa") is not None:
        if o.get("adc_full_scale_v") is None:
            raise ParameterError("--adc-full-scale-v", None, "the ADC's full scale in V with --mic-sensitivity-mv-pa "
                                 "(1 for a file in volts)")
        fs_v = o["adc_full_scale_v"]
        scale = pa_per_unit_from_sensitivity(o["mic_sensitivity_mv_pa"], fs_v)
        note = (f"microphone {o['mic_sensitivity_mv_pa']:g} mV/Pa, ADC full scale {fs_v:g} V: "
                f"{scale:.6g} Pa per unit")
    elif o.get("mic_calibrator") is not None:
        if o.get("calibrator_db") is None:
            raise ParameterError("--calibrator-db", None, "94 or 114 (dB SPL) with --mic-calibrator")
        scale, note = microphone_scale(o["mic_calibrator"], o["calibrator_db"], acoustic, rate_hz)
    if o.get("adc_full_scale_v") is not None and o.get("mic_sensitivity_mv_pa") is None:
        raise ParameterError("--adc-full-scale-v", o["adc_full_scale_v"], "with --mic-sensitivity-mv-pa")
    for name in ("pm_gain", "pm_offset_pa"):
        v = o[name]
        if not np.isfinite(v) or (name == "pm_gain" and v == 0):
            raise ParameterError("--" + name.replace("_", "-"), v, "a finite number" + (" other than 0" if
                                 name == "pm_gain" else ""))
    if o.get("pm_zero_s") is not None and not (np.isfinite(o["pm_zero_s"]) and o["pm_zero_s"] > 0):
        raise ParameterError("--pm-zero-s", o["pm_zero_s"], "a duration > 0 (s)")
    return Calibration(scale, note, o["pm_gain"], o["pm_offset_pa"], o.get("pm_zero_s"))


def pressure_log_from_options(o: dict):
    """The :class:`artmouth.sources.front_door.PressureLog` of ``--pm-log`` and its options (None without)."""
    from artmouth.errors import ParameterError
    from artmouth.sources.front_door import PressureLog

    if o.get("pm_log") is None:
        for k in ("pm_channel", "pm_rate"):
            if o.get(k) is not None:
                raise ParameterError("--" + k.replace("_", "-"), o[k], "with --pm-log")
        return None
    for k, v in (("--pm-offset", o["pm_offset"]), ("--pm-drift", o["pm_drift"])):
        if not np.isfinite(v) or (k == "--pm-drift" and abs(v) >= 1e5):
            raise ParameterError(k, v, "a finite number" + (" of ppm, |drift| < 1e5" if k == "--pm-drift" else " (s)"))
    return PressureLog(o["pm_log"], o.get("pm_channel"), float(o["pm_offset"]), float(o["pm_drift"]), o.get("pm_rate"))


def source_options(f):
    """The options every command that opens a recording shares (channels, rates, the pressure log)."""
    opts = [
        click.option("--acoustic-channel", default="0", show_default=True,
                     help="Channel of the acoustic pressure: a name (TDMS 'group/channel', HDF5/MATLAB dataset, "
                          "CSV column) or an index from 0."),
        click.option("--rate", "rate_hz", type=float, help="Sample rate (Hz) of a file that does not state it "
                     "(HDF5, MATLAB, TDMS without wf_increment)."),
        click.option("--pm-log", type=click.Path(dir_okay=False, path_type=Path),
                     help="A separate mouth-pressure log (CSV, or any readable format) with its own rate and clock."),
        click.option("--pm-channel", help="The log's channel (name or index; default the first)."),
        click.option("--pm-offset", type=float, default=0.0, show_default=True,
                     help="The log's clock at the sound's t = 0 (s): t_log = offset + t (1 + drift)."),
        click.option("--pm-drift", type=float, default=0.0, show_default=True,
                     help="The log's clock runs fast by this many ppm against the sound's."),
        click.option("--pm-rate", type=float, help="The log's sample rate (Hz) when it does not state it."),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


@click.command("analyze", cls=OneLineCommand)
@click.argument("recording", type=click.Path(dir_okay=False, path_type=Path))
@source_options
@click.option("--mouth-channel", help="Channel of the mouth pressure (name or index; default the second channel "
              "of a file with two or more; 'none': acoustic only).")
@click.option("--acoustic-scale", type=float, default=None,
              help="Microphone calibration: Pa per unit (per full scale for integer audio).")
@click.option("--mic-sensitivity-mv-pa", type=float, help="Microphone calibration: sensitivity (mV/Pa) ...")
@click.option("--adc-full-scale-v", type=float,
              help="... and the ADC's full scale (V per unit: 1 for a file in volts).")
@click.option("--mic-calibrator", type=click.Path(dir_okay=False, path_type=Path),
              help="Microphone calibration: a recording of a calibrator tone (same channel) ...")
@click.option("--calibrator-db", type=float, help="... at this level (94 or 114 dB SPL).")
@click.option("--mouth-scale", "--pm-gain", "pm_gain", type=float, default=1.0, show_default=True,
              help="Pressure sensor gain: Pa per unit (per full scale for integer audio).")
@click.option("--pm-offset-pa", type=float, default=0.0, show_default=True, help="Pressure sensor offset (Pa), added.")
@click.option("--pm-zero-s", type=float, help="The first S seconds are at zero pressure: their mean Pm is subtracted.")
@click.option("--align", "align_first", is_flag=True,
              help="With --pm-log: measure the log's offset and drift (`artmouth align`) and apply them.")
@click.option("--pm-from", "pm_from", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="For a WAV/CSV of the acoustic pressure only (e.g. from `export --to wav`): the MCAP run "
                   "that gives the mouth pressure, f1, W and rho. A WAV starts at the run's t = 0, a CSV's times "
                   "are the run's clock; they must overlap the run (the shared span is analysed).")
@click.option("--f1", "f1_hz", type=float, help="First pipe-mode frequency (Hz).")
@click.option("--fingering", help="Fingering note (e.g. G4) giving f1 when --f1 is absent.")
@click.option("--W", "--w", "W_m", type=float, help="Flue exit to labium distance (m).")
@click.option("--rho", "--rho-kg-m3", "rho", type=float, help="Air density (kg/m^3), default 1.2.")
@click.option("--modes", "modes_text", help="Mode frequencies (Hz), comma separated, for "
              "inharmonic fingerings; default k*f1.")
@click.option("--window-periods", type=float, default=4.0, show_default=True,
              help="Mode-amplitude window (Blackman-Harris) in periods of f1: 4 keeps a neighbour 1 f1 away "
                   "below -90 dB with a 10-90 % rise of 1.44 periods. At most 2^20 samples (zero-padded 4x to 2^22 FFT "
                   "points: the memory bound), e.g. 8220 periods at 50 kHz with f1 = 392 Hz.")
@click.option("--w-uncertainty-m", type=float, help="Lab's standard uncertainty of W (m; default 1e-4).")
@click.option("--sensor-gain-uncertainty", type=float,
              help="Lab's relative standard uncertainty of the pressure sensor's gain (default 0.005).")
@click.option("--sensor-offset-uncertainty-pa", type=float,
              help="Lab's standard uncertainty of the pressure sensor's offset (Pa; default 1).")
@click.option("--sensor-bandwidth-hz", type=float,
              help="The pressure sensor's -3 dB bandwidth (Hz): its lag on a ramp enters the budgets.")
@click.option("--per-note", is_flag=True,
              help="Several notes in one file: each note (between silences of 0.25 s) takes its own f1, its "
                   "lowest regime's playing frequency, and its registers are relative to it.")
@click.option("--fingerings", "fingerings_file", type=click.Path(dir_okay=False, path_type=Path),
              help="A fingering track: CSV rows t_start_s,t_stop_s,fingering (a note name, e.g. G4); implies "
                   "--per-note, each note taking its fingering's f1.")
@click.option("--tuning-hz", type=float, default=440.0, show_default=True,
              help="A4 of the note names (--fingerings, and the names --per-note gives).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the results as JSON to this file ('-' for stdout).")
@click.option("--figures", type=click.Path(file_okay=False, path_type=Path),
              help="Write the transition diagram, spectrogram and pressure figures here.")
@click.option("--force", is_flag=True, help="Replace existing output files (--json, the figures).")
@click.option("--list-channels", is_flag=True, help="Print RECORDING's channels (name, rate, duration) and stop.")
@click.option("--explain", "explain_t", type=float, default=None, metavar="T",
              help="Print, for the detection frame nearest T (s), what the estimator saw and why it chose "
                   "that regime (reads the samples around T again).")
def analyze(recording, f1_hz, fingering, W_m, rho, modes_text, window_periods, json_out, figures, force, pm_from,
            align_first, list_channels, explain_t, **o):
    """Analyse RECORDING (.mcap run; audio: WAV, RF64, W64, FLAC, AIFF, MP3; NI TDMS; HDF5; MATLAB; CSV):
    regime transitions, hysteresis, whistle tones and non-periodic fraction (paper section V)."""
    try:
        import dataclasses

        from artmouth.acoustics.analysis_settings import AnalysisSettings
        from artmouth.outputs import atomic_output, check_output
        from artmouth.sources.front_door import AUTO, align, analyze_path

        def warn(m):
            click.echo(f"warning: {m}", err=True)

        if list_channels:
            from artmouth.sources.channel_files import open_channels

            f = open_channels(recording, o["rate_hz"])
            try:
                for i, name in enumerate(f.names):
                    rate, n = f.rates[i], f.lengths[i]
                    span = f"{rate:g} Hz, {n} samples ({n / rate:.6g} s)" if rate > 0 else f"{n} samples, no rate"
                    click.echo(f"{i}\t{name}\t{span}")
            finally:
                f.close()
            return
        to_stdout = json_out is not None and str(json_out) == "-"
        if json_out is not None and not to_stdout:
            check_output(json_out, inputs=(recording,), force=force, what="--json")
        lab = {k: o.pop(k) for k in ("w_uncertainty_m", "sensor_gain_uncertainty", "sensor_offset_uncertainty_pa",
                                     "sensor_bandwidth_hz") if o.get(k) is not None}
        notes = {"per_note": bool(o.pop("per_note")), "tuning_hz": o.pop("tuning_hz")}
        fingerings_file = o.pop("fingerings_file")
        if fingerings_file is not None:
            from artmouth.acoustics.notes import read_track

            notes["fingering_track"] = tuple(read_track(fingerings_file))
        settings = AnalysisSettings(window_periods=window_periods, **lab, **notes)
        acoustic = o["acoustic_channel"]
        log = pressure_log_from_options(o)
        if pm_from is not None and log is not None:
            from artmouth.errors import ParameterError

            raise ParameterError("--pm-log", str(log.path), "one source of the mouth pressure, not with --pm-from")
        if align_first:
            if log is None:
                from artmouth.errors import ParameterError

                raise ParameterError("--align", True, "with --pm-log")
            a = align(recording, log, acoustic=acoustic, rate_hz=o["rate_hz"])
            click.echo(f"aligned {log.path.name}: offset {a.offset_s:+.6f} s, drift {a.drift_ppm:+.2f} ppm "
                       f"(correlations {a.correlations[0]:.2f}, {a.correlations[1]:.2f})", err=True)
            log = dataclasses.replace(log, offset_s=a.offset_s, drift_ppm=a.drift_ppm)
        if pm_from is not None:
            from artmouth.acoustics.analysis import analyze as analyze_recording
            from artmouth.io.acoustic_input import recording_with_mouth_from_run

            if not str(acoustic).strip().isdigit():
                from artmouth.errors import ParameterError

                raise ParameterError("--acoustic-channel", acoustic, "an index from 0 with --pm-from (a WAV or CSV)")
            cal = calibration_from_options(o, acoustic, o["rate_hz"])
            rec = recording_with_mouth_from_run(recording, pm_from, acoustic_channel=int(acoustic),
                                                acoustic_scale=cal.acoustic_pa_per_unit or 1.0, f1_hz=f1_hz,
                                                W_m=W_m, rho_kg_m3=rho, fingering=fingering,
                                                mode_frequencies_hz=_modes(modes_text), on_warning=warn)
            result = analyze_recording(rec, settings)
        else:
            mouth = o["mouth_channel"]
            mouth = AUTO if mouth is None else _channel(mouth)
            cal = None if Path(recording).suffix.lower() == ".mcap" else \
                calibration_from_options(o, acoustic, o["rate_hz"])
            result = analyze_path(recording, settings, acoustic=acoustic, mouth=mouth, pressure_log=log,
                                  rate_hz=o["rate_hz"], calibration=cal, f1_hz=f1_hz, W_m=W_m, rho_kg_m3=rho,
                                  fingering=fingering, mode_frequencies_hz=_modes(modes_text), on_warning=warn)
        d = result.to_dict()
        for w in d.get("warnings", []):
            click.echo(f"warning: {w}", err=True)
        if d["recording"].get("W_m") is None and d["recording"].get("mode") != "acoustic_only":
            click.echo("warning: no W (--W): the flue-exit to labium distance is unknown, so theta is not "
                       "computed (regimes, times and Pm are)", err=True)
        text = json.dumps(d, indent=2)
        if to_stdout:
            click.echo(text)
        else:
            click.echo(_summary(d))
            if json_out is not None:
                with atomic_output(json_out, inputs=(recording,), force=force, what="--json") as tmp:
                    tmp.write_text(text + "\n")
        if figures is not None:
            for p in _save_figures(result, figures, force, inputs=(recording, json_out)):
                click.echo(f"wrote {p}", err=to_stdout)
        if explain_t is not None:
            from artmouth.acoustics.explain import explain, explain_span

            t0, t1 = explain_span(result, explain_t)
            if Path(recording).suffix.lower() == ".mcap":
                from artmouth.io.acoustic_input import acoustic_segment

                seg = acoustic_segment(recording, t0, t1, result.recording.acoustic_rate_hz,
                                       float(d["recording"].get("t0_s") or 0.0))
            else:
                from artmouth.sources.front_door import SoundSource

                with SoundSource(recording, acoustic, None, None, o["rate_hz"], cal) as src:
                    off = float(d["recording"].get("t0_s") or 0.0)  # the analysed span's start (--pm-log)
                    seg = src.read_acoustic(t0 + off, t1 + off)
            for line in explain(result, seg, t0, explain_t):
                click.echo(line, err=to_stdout)
    except ArtmouthError as e:
        fail(str(e), e.exit_code)
