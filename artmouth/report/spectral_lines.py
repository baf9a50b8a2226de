"""The physical non-harmonic lines of a run's exported sound, reported as predictions (only aliases are judged).

Aliasing is tested elsewhere (tests/instruments/test_alias_two_rates.py); the other non-harmonic lines are what
the model predicts: the dither's sidebands ``k f0 +- m f_d``, pipe-mode combinations ``+-f_p + k f0`` and lines
at a pipe resonance itself (driven by the turbulence noise, or a mode sounding weakly beside the regime), and the
rest ("other": e.g. the first tenths of a second after a regime change). :func:`run_lines` measures them on the
steady segments of an MCAP run (:func:`artmouth.instruments.aliasing.run_purity`: 0.2 s every 1 s, the run's
dither as the known modulation), :func:`summarise` gives per kind the number of segments where one is present,
the largest and the median of the per-segment largest level (dB re the fundamental), with no pass/fail.
"""

from __future__ import annotations

import statistics
from pathlib import Path

import numpy as np

from artmouth.instruments.aliasing import SegmentPurity, run_purity

#: kinds reported, in order, with what each is (the alias kind is the test's; here only its level is listed)
KINDS = {"sideband": "dither sidebands k f0 +- m f_d", "pipe_resonance": "at a pipe resonance (noise-driven)",
         "pipe_combination": "pipe-mode combinations +-f_p + k f0", "other": "other (e.g. regime-change transients)",
         "alias": "at an alias position |k f0 - j fs|, periodic segments (tested, not here)"}


def run_lines(path: str | Path) -> tuple[list[SegmentPurity], dict]:
    """Steady segments of the run at ``path`` with their non-harmonic lines, and ``{fs_hz, modulation_hz,
    fingering}``."""
    from artmouth.instruments.recorder import load_fingering
    from artmouth.io.acoustic_input import open_mcap, run_modulation_hz

    run = open_mcap(path)
    ac = run.acoustic_arrays()
    meta = dict(run.metadata or {})
    t, p = np.asarray(ac["t_s"]), np.asarray(ac["p_acoustic_pa"], dtype=np.float64)
    fs = 1.0 / float(np.median(np.diff(t[:2000])))
    fing = load_fingering(meta["instrument"]["fingering"])
    mods = tuple(run_modulation_hz(meta))
    res = run_purity(p, fs, pipe_modes=[(m.f, m.Q) for m in fing.modes], modulation_hz=mods)
    return res, {"fs_hz": fs, "modulation_hz": list(mods), "fingering": fing.name}


def _kind(line) -> str:
    if line.kind == "pipe":
        return "pipe_resonance" if line.k == 0 else "pipe_combination"
    return line.kind


def summarise(res: list[SegmentPurity]) -> dict:
    """Per kind: segments where a line of that kind is present, the largest level and the median of the
    per-segment largest (dB re the fundamental), and the segment (t, f0, f) of the largest. Alias lines count in
    the periodic segments only: in a quasi-periodic one (a pipe-mode combination at -60 dB or more) the alias test
    cannot tell a pipe comb from an alias comb (both have spacing f0), so high-k "aliases" there are coincidences
    (:mod:`artmouth.instruments.aliasing`)."""
    out: dict = {"segments": len(res), "periodic_segments": int(sum(bool(r.periodic) for r in res)), "kinds": {}}
    for kind in KINDS:
        per = []
        for r in res:
            if kind == "alias" and not r.periodic:
                continue
            of = [ln for ln in r.lines if _kind(ln) == kind]
            if of:
                top = max(of, key=lambda ln: ln.level_db)
                per.append((float(top.level_db), float(r.t_s), float(r.f0_hz), float(top.f_hz)))
        if per:
            lv, t, f0, f = max(per)
            out["kinds"][kind] = {"segments": len(per), "max_db": lv, "median_db": statistics.median(p[0] for p in per),
                                  "at": {"t_s": t, "f0_hz": f0, "f_hz": f}}
        else:
            out["kinds"][kind] = {"segments": 0, "max_db": None, "median_db": None, "at": None}
    return out


def markdown_table(summaries: dict[str, dict]) -> str:
    """One row per run: per kind ``max / median dB (segments)``."""
    names = (v.replace("|", "\\|") for v in KINDS.values())  # |k f0 - j fs| inside a table cell
    head = "| run | steady segments | " + " | ".join(names) + " |\n|" + "---|" * (len(KINDS) + 2) + "\n"
    body = []
    for name, s in summaries.items():
        cells = []
        for kind in KINDS:
            k = s["kinds"][kind]
            cells.append("none" if not k["segments"] else
                         f"{k['max_db']:.1f} / {k['median_db']:.1f} dB ({k['segments']})")
        body.append(f"| {name} | {s['segments']} | " + " | ".join(cells) + " |")
    return head + "\n".join(body) + "\n"
