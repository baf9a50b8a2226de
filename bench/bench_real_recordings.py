"""Bench: artmouth's register changes on real recordings made elsewhere.

For each recording of data/recordings/ (see its README.md): run artmouth's analysis,
take its register changes (transitions between two pipe modes, from_regime >= 1 and
to_regime >= 1; onsets and offsets are not register changes) and match them to the
reference reading (``reading.json``, bench/reference_reading.py) with the rule fixed
before any result: same from/to registers, artmouth's time inside the reading's
window widened by ``WIDEN_S`` each side, one-to-one, nearest first. A direction-only
match (up/down, registers ignored) is counted beside. Prints per recording, for the
tuning set, the held-out set and in all: reading changes, found, missed, spurious,
playing minutes, spurious per minute, found %, and the goal verdict (>= 95 % found,
<= 1 spurious per minute of playing, on each set).

Modes: ``pressure`` feeds the logged breath pressure as the mouth pressure;
``acoustic`` uses the acoustic-only analysis (a Recording without a mouth channel).

    python bench/bench_real_recordings.py [--mode both] [--audio-dir DIR] [--json FILE] [--quick]

``--quick``: one recording (the first whose audio is here), the pressure mode only; without the audio
(it is not in the repository: tools/siamese_flute_excerpts.py makes it) it says so and exits 0.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this repository's artmouth and bench
from artmouth.acoustics import AnalysisSettings, Recording, analyze  # noqa: E402  (needs the path above)
from bench.reference_reading import RECORDINGS, audio_dirs, find_audio, load_mono  # noqa: E402

WIDEN_S = 0.5
GOAL_FOUND = 0.95
GOAL_SPURIOUS_PER_MIN = 1.0
#: the instrument's flue-exit to labium distance is not known; it only scales theta
W_NOMINAL_M = 4.0e-3
#: mouth-pressure grid for the logged breath pressure (Hz), interpolated linearly
PRESSURE_GRID_HZ = 100.0
MODES = ("pressure", "acoustic")


@dataclass
class Match:
    """Outcome of matching one recording's changes: indices into the two lists."""

    found: list[tuple[int, int]] = field(default_factory=list)  # (reading index, artmouth index)
    missed: list[int] = field(default_factory=list)
    spurious: list[int] = field(default_factory=list)


def register_changes(transitions: list[dict]) -> list[dict]:
    """artmouth's register changes ({t_s, from_register, to_register}) from the
    ``to_dict()["transitions"]`` list: both regimes are pipe modes (>= 1)."""
    out = []
    for tr in transitions:
        a, b = int(tr["from_regime"]), int(tr["to_regime"])
        if a >= 1 and b >= 1 and a != b:
            t = tr["time_s"] if "time_s" in tr else tr["t_s"]
            out.append({"t_s": float(t), "from_register": a, "to_register": b})
    return sorted(out, key=lambda c: c["t_s"])


def match(reading: list[dict], found_by_artmouth: list[dict], widen_s: float = WIDEN_S,
          direction_only: bool = False) -> Match:
    """One-to-one match, nearest first: an artmouth change matches a reading change when
    its time is in the reading's ``window_s`` (or [t_s, t_s]) widened by ``widen_s`` and
    the registers agree (or, ``direction_only``, the directions)."""
    pairs = []
    for i, r in enumerate(reading):
        lo, hi = r.get("window_s", [r["t_s"], r["t_s"]])
        up_r = r["to_register"] > r["from_register"]
        for j, a in enumerate(found_by_artmouth):
            if not lo - widen_s <= a["t_s"] <= hi + widen_s:
                continue
            if direction_only:
                same = (a["to_register"] > a["from_register"]) == up_r
            else:
                same = (a["from_register"], a["to_register"]) == (r["from_register"], r["to_register"])
            if same:
                pairs.append((abs(a["t_s"] - r["t_s"]), i, j))
    m = Match()
    used_r: set[int] = set()
    used_a: set[int] = set()
    for _, i, j in sorted(pairs):
        if i not in used_r and j not in used_a:
            used_r.add(i)
            used_a.add(j)
            m.found.append((i, j))
    m.found.sort()
    m.missed = [i for i in range(len(reading)) if i not in used_r]
    m.spurious = [j for j in range(len(found_by_artmouth)) if j not in used_a]
    return m


def load_pressure(path: Path, duration_s: float) -> np.ndarray:
    """The logged breath pressure (Pa) on a uniform PRESSURE_GRID_HZ grid over the audio."""
    t, p = np.loadtxt(path, delimiter=",", skiprows=1, unpack=True, ndmin=2)
    grid = np.arange(int(np.ceil(duration_s * PRESSURE_GRID_HZ)) + 1) / PRESSURE_GRID_HZ
    return np.interp(grid, t, p)


def acoustic_only_recording(x: np.ndarray, fs: float, f1: float, source: str) -> tuple[Recording, str]:
    """A Recording without a mouth channel (artmouth's acoustic-only mode), and a note saying so."""
    return (Recording(acoustic_pa=x, acoustic_rate_hz=fs, mouth_pa=None, mouth_rate_hz=None, f1_hz=f1,
                      W_m=None, source=source), "acoustic-only Recording (mouth_pa=None)")


def bench_one(ident: str, mode: str, audio_dir: str | None, settings: AnalysisSettings,
              definition: str = "playing_frequency") -> dict:
    """Analyse one recording in one mode and match it to its reading; ``definition``: artmouth's
    register changes by the playing frequency (``register_changes``) or by the paper's amplitude
    crossing (``transitions``)."""
    folder = RECORDINGS / ident
    meta = json.loads((folder / "recording.json").read_text())
    reading = json.loads((folder / "reading.json").read_text())
    audio = find_audio(ident, meta["audio"], audio_dir)
    if audio is None:
        raise FileNotFoundError(f"{ident}/{meta['audio']} not found in "
                                f"{', '.join(str(d) for d in audio_dirs(audio_dir))}")
    x, fs = load_mono(audio)
    f1 = float(meta["f1_hz"])
    if mode == "pressure":
        pressure = find_audio(ident, meta["pressure"], audio_dir)
        if pressure is None:
            raise FileNotFoundError(f"{ident}/{meta['pressure']} not found beside the audio")
        rec = Recording(acoustic_pa=x, acoustic_rate_hz=fs, mouth_pa=load_pressure(pressure, len(x) / fs),
                        mouth_rate_hz=PRESSURE_GRID_HZ, f1_hz=f1, W_m=W_NOMINAL_M, source=str(audio))
        how = f"logged breath pressure as mouth pressure (W = {W_NOMINAL_M * 1e3:g} mm nominal)"
    else:
        rec, how = acoustic_only_recording(x, fs, f1, str(audio))
    result = analyze(rec, settings)
    d = result.to_dict()
    changes = register_changes(d["register_changes"] if definition == "playing_frequency" else d["transitions"])
    strict = match(reading["changes"], changes)
    loose = match(reading["changes"], changes, direction_only=True)
    return {"id": ident, "held_out": bool(meta["held_out"]), "mode": mode, "how": how,
            "reading_changes": len(reading["changes"]), "artmouth_changes": len(changes),
            "found": len(strict.found), "missed": len(strict.missed), "spurious": len(strict.spurious),
            "found_direction_only": len(loose.found), "spurious_direction_only": len(loose.spurious),
            "playing_min": reading["playing_s"] / 60.0,
            "artmouth": changes, "missed_at_s": [reading["changes"][i]["t_s"] for i in strict.missed],
            "spurious_at_s": [changes[j]["t_s"] for j in strict.spurious]}


def totals(rows: list[dict]) -> dict:
    """Summed counts, found %, spurious per minute and the goal verdict of some rows."""
    keys = ("reading_changes", "artmouth_changes", "found", "missed", "spurious", "found_direction_only",
            "spurious_direction_only", "playing_min")
    s: dict = {k: sum(r[k] for r in rows) for k in keys}
    s["found_pct"] = 100.0 * s["found"] / s["reading_changes"] if s["reading_changes"] else float("nan")
    s["found_direction_only_pct"] = (100.0 * s["found_direction_only"] / s["reading_changes"]
                                     if s["reading_changes"] else float("nan"))
    s["spurious_per_min"] = s["spurious"] / s["playing_min"] if s["playing_min"] else float("nan")
    s["pass"] = bool(s["found_pct"] >= 100 * GOAL_FOUND and s["spurious_per_min"] <= GOAL_SPURIOUS_PER_MIN)
    return s


def _line(name: str, r: dict) -> str:
    pct = r.get("found_pct", 100.0 * r["found"] / r["reading_changes"] if r["reading_changes"] else float("nan"))
    spm = r["spurious"] / r["playing_min"] if r["playing_min"] else float("nan")
    return (f"{name:<16} {r['reading_changes']:>7} {r['found']:>5} {r['missed']:>6} {r['spurious']:>8} "
            f"{r['playing_min']:>8.2f} {spm:>9.2f} {pct:>7.1f} {r['found_direction_only']:>8}")


def report(rows: list[dict], mode: str, how: set[str]) -> dict:
    """Print one mode's table and return its JSON summary."""
    print(f"\n== mode {mode}: {'; '.join(sorted(how))}")
    print(f"{'recording':<16} {'reading':>7} {'found':>5} {'missed':>6} {'spurious':>8} {'play_min':>8} "
          f"{'spur/min':>9} {'found%':>7} {'dir_only':>8}")
    for r in rows:
        print(_line(r["id"] + (" *" if r["held_out"] else ""), r))
    sets = {"tuning": totals([r for r in rows if not r["held_out"]]),
            "held_out": totals([r for r in rows if r["held_out"]]),
            "all": totals(rows)}
    for name, s in sets.items():
        print(_line(name, s) + f"   {'PASS' if s['pass'] else 'FAIL'}")
    verdict = all(s["pass"] for s in sets.values())
    print(f"goal (>= {100 * GOAL_FOUND:g} % found, <= {GOAL_SPURIOUS_PER_MIN:g} spurious/min, tuning and held out): "
          f"{'PASS' if verdict else 'FAIL'}   (* = held out)")
    return {"mode": mode, "how": sorted(how), "recordings": rows, **sets, "pass": verdict}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=(*MODES, "both"), default="both")
    ap.add_argument("--audio-dir", help="folder holding <id>/audio.wav and pressure.csv")
    ap.add_argument("--json", help="write the numbers to this JSON file")
    ap.add_argument("--only", action="append", help="run only this recording id (repeatable)")
    ap.add_argument("--definition", choices=("playing_frequency", "amplitude_crossing"),
                    default="playing_frequency", help="which of artmouth's register changes to match")
    ap.add_argument("--quick", action="store_true",
                    help="one recording, pressure mode (no audio here: says so and exits 0)")
    args = ap.parse_args(argv)
    ids = sorted(p.parent.name for p in RECORDINGS.glob("*/reading.json"))
    if args.quick:
        have = [i for i in ids if find_audio(i, "audio.wav", args.audio_dir) is not None]
        if not have:
            print(f"--quick: no recording's audio in {', '.join(str(d) for d in audio_dirs(args.audio_dir))} "
                  "(make them with tools/siamese_flute_excerpts.py): nothing measured")
            return 0
        ids, args.mode = have[:1], "pressure"
    if args.only:
        unknown = sorted(set(args.only) - set(ids))
        if unknown:
            print(f"error: --only {unknown[0]}: not a recording of {RECORDINGS} (have {', '.join(ids)})",
                  file=sys.stderr)
            return 2
        ids = [i for i in ids if i in args.only]
    missing = [i for i in ids if find_audio(i, "audio.wav", args.audio_dir) is None]
    if missing:
        print(f"error: --audio-dir: no {missing[0]}/audio.wav in "
              f"{', '.join(str(d) for d in audio_dirs(args.audio_dir))} "
              "(make them with tools/siamese_flute_excerpts.py)", file=sys.stderr)
        return 2
    settings = AnalysisSettings()
    print(f"matching: same from/to registers, time within the reading's window +- {WIDEN_S:g} s, one-to-one")
    goal = {"found_min": GOAL_FOUND, "spurious_per_min_max": GOAL_SPURIOUS_PER_MIN}
    out: dict[str, Any] = {"widen_s": WIDEN_S, "goal": goal, "modes": {}}
    for mode in (MODES if args.mode == "both" else (args.mode,)):
        rows = [bench_one(i, mode, args.audio_dir, settings, args.definition) for i in ids]
        out["modes"][mode] = report(rows, mode, {r["how"] for r in rows})
    if args.json:
        tmp = Path(args.json).with_suffix(".tmp")
        tmp.write_text(json.dumps(out, indent=1, default=float) + "\n")
        tmp.replace(args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
