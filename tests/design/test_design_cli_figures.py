"""`artmouth design ...` / `artmouth identify ...`: the figure files, the text reports and the option errors.

A figure written by a command must be a file of the format its name says that matplotlib reads back
at the figure's size; each text report must give the numbers of the models it reports on; every bad
request is one ``error:`` line with exit code 2 and leaves no file behind.
"""

from __future__ import annotations

import json
import math
import re

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import pytest
import yaml
from click.testing import CliRunner
from design_helpers import RIG, experiment_run

from artmouth.cli import ArtmouthGroup
from artmouth.commands import design_options
from artmouth.commands.design import FIGURES, design
from artmouth.commands.design_options import parse_controller, parse_points
from artmouth.commands.identify import identify
from artmouth.errors import ParameterError
from artmouth.experiments import identification as ex
from artmouth.regulate import linear as lin
from artmouth.report import paper_figures as pf

cli = ArtmouthGroup(name="artmouth", commands={"design": design, "identify": identify})
SMALL, BODE = (720, 504), (768, 672)  # pixels (width, height) of the 6.0 x 4.2 and 6.4 x 5.6 in figures at 120 dpi


def run(args):
    return CliRunner().invoke(cli, args)


def png_size(path) -> tuple[int, int]:
    img = mpimg.imread(path)  # raises if it is not an image matplotlib reads
    assert img.ndim == 3 and img[..., :3].std() > 0.05  # not blank
    return img.shape[1], img.shape[0]


def one_error_line(r, needle: str) -> str:
    assert r.exit_code == 2, r.output
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    return lines[0]


@pytest.fixture
def captured(monkeypatch):
    """The figures the commands save (paper_figures.save still writes them)."""
    figs: list = []
    real = pf.save

    def save(fig, path):
        figs.append((fig, str(path)))
        real(fig, path)

    monkeypatch.setattr(pf, "save", save)
    return figs


# ------------------------------------------------------------------ design figure N
@pytest.mark.parametrize("number", FIGURES)
def test_design_figure_writes_a_png_matplotlib_reads_back(tmp_path, captured, number):
    out = tmp_path / f"fig{number}.png"
    r = run(["design", "figure", number, "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert r.stdout == f"figure written to {out}\n"
    assert png_size(out) == (BODE if number in ("10", "11") else SMALL)
    assert not list(tmp_path.glob("*partial*"))  # written aside, then renamed
    (fig, _), = captured
    ax = fig.axes[0]
    if number in ("4", "5", "7", "8", "12", "13"):
        assert ax.get_title().startswith(f"Fig. {number}:")
    else:  # Bode pairs: magnitude over phase, one curve per operating point (10 Pa, 3 kPa)
        assert len(fig.axes) == 2 and ax.get_ylabel() == "Magnitude [dB]"
        assert sum(not line.get_label().startswith("_") for line in ax.lines) == 2
    if number in ("12", "13"):  # the simulated rig's steps are drawn over the predictions
        assert sum(line.get_label().endswith("(simulated rig)") for line in ax.lines) == 2


def test_design_figure_pdf_and_no_overwrite_without_force(tmp_path):
    out = tmp_path / "fig10.pdf"
    assert run(["design", "figure", "10", "-o", str(out)]).exit_code == 0
    data = out.read_bytes()
    assert data.startswith(b"%PDF-") and b"%%EOF" in data[-64:]
    one_error_line(run(["design", "figure", "11", "-o", str(out)]), "exists")
    assert out.read_bytes() == data  # refused before anything was computed or written
    assert run(["design", "figure", "11", "-o", str(out), "--force"]).exit_code == 0
    assert out.read_bytes() != data


def test_unknown_figure_format_is_one_error_and_no_file(tmp_path):
    out = tmp_path / "f.xyz"
    line = one_error_line(run(["design", "bode", "-o", str(out)]), f"cannot write the figure {str(out)!r}")
    assert "'xyz' is not supported" in line
    assert list(tmp_path.iterdir()) == []  # no figure and no temporary file left


@pytest.mark.xfail(strict=True, reason="a figure name without a suffix is reported as \"Format 'partial' is not "
                   "supported\": the temporary file's suffix, not the user's name")
def test_figure_name_without_suffix_is_reported_in_the_users_terms(tmp_path):
    line = one_error_line(run(["design", "bode", "-o", str(tmp_path / "fig")]), "cannot write the figure")
    assert "partial" not in line


# ------------------------------------------------------------------ design nichols / step / tune: text reports
def test_nichols_text_simulation_agrees_and_figure(tmp_path, captured):
    out = tmp_path / "nichols.png"
    r = run(["design", "nichols", "--points", "10,3000", "--controller", "kp=0.3,ki=700", "--simulate",
             "-o", str(out)])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0].startswith("friction play in the loop")
    low = next(line for line in lines if line.strip().startswith("10 Pa:"))
    assert "no stable limit cycle" in low and "simulated: no oscillation" in low
    high = next(line for line in lines if line.strip().startswith("3000 Pa:"))
    m = re.search(r"limit cycle ([\d.]+) Hz, pressure ([\d.]+) Pa.*simulated: ([\d.]+) Hz, ([\d.]+) Pa", high)
    assert m, high
    f_pred, a_pred, f_sim, a_sim = map(float, m.groups())
    assert f_sim == pytest.approx(f_pred, rel=0.1) and a_sim == pytest.approx(a_pred, rel=0.2)  # the rig cycles
    assert png_size(out) == (768, 624)  # 6.4 x 5.2 in
    (fig, _), = captured
    assert sum("cycle 3000 Pa" in line.get_label() for line in fig.axes[0].lines) >= 1


@pytest.mark.parametrize("controller, title", [("fixed", "Fig. 12"), ("adaptive", "Fig. 13")])
def test_step_text_matches_json_and_picks_the_figure_of_its_schedule(tmp_path, captured, controller, title):
    out = tmp_path / "steps.png"
    args = ["design", "step", "--points", "10,3000", "--controller", controller, "--simulate"]
    r = run([*args, "-o", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(run([*args, "--json"]).stdout)
    rows = [line for line in r.stdout.splitlines() if " Pa: rise " in line]
    assert len(rows) == 2
    for row, pred, sim in zip(rows, d["steps"], d["simulated"], strict=True):
        assert row.strip().startswith(f"{pred['pm0_pa']:g} Pa: rise {pred['rise_time_s'] * 1e3:.3g} ms")
        assert f"simulated rise {sim['rise_time_s'] * 1e3:.3g} ms" in row
        assert sim["rise_time_s"] == pytest.approx(pred["rise_time_s"], rel=0.35)  # model and rig agree
    (fig, _), = captured
    assert fig.axes[0].get_title().startswith(title)


def test_tune_text_reports_the_spec_and_warns_of_an_unstable_point():
    r = run(["design", "tune", "--points", "10,3000"])
    assert r.exit_code == 0, r.output
    first, second, *rows = r.stdout.splitlines()
    m = re.fullmatch(r"PI at 3000 Pa for GM >= 2 dB, PM >= 45 deg: kp = ([\d.]+) V/kPa, ki = ([\d.]+) V/\(kPa s\)"
                     r"  \(GM ([\d.]+) dB, PM ([\d.]+) deg\)", first)
    assert m, first
    kp, ki, gm, pm = map(float, m.groups())
    assert gm >= 2.0 - 0.005 and pm >= 45.0 - 0.05  # the spec is met at the reference point
    assert m.group(4) == "45.0" or m.group(3) == "2.00"  # ... and one margin is tight: the gains are maximal
    assert second.startswith("beta (eq. 27) at 3000 Pa: ") and second.endswith("; margins with it:")
    by_point = {row.split(" Pa:")[0].strip(): row for row in rows if " Pa: ki " in row}
    assert set(by_point) == {"10", "3000"}
    assert by_point["3000"].endswith(" stable") and by_point["10"].endswith("UNSTABLE")
    assert rows[-1].startswith("warning: with this beta the loop is unstable at 10 Pa")  # eq. 27 over-compensates
    r = run(["design", "tune", "--points", "10,3000", "--all-points"])
    assert r.exit_code == 0, r.output
    assert "beta (eq. 27) at every point: " in r.stdout and "warning" not in r.stdout
    rows = [row for row in r.stdout.splitlines() if " Pa: ki " in row]
    assert len(rows) == 2 and all(row.endswith(" stable") for row in rows)
    assert all(float(re.search(r"GM ([-\d.]+) dB", row).group(1)) >= 2.0 - 0.005 for row in rows)


# ------------------------------------------------------------------ identify: text reports and figures
def test_identify_text_reports_and_figures(tmp_path):
    arm = experiment_run("armature").save(tmp_path / "arm.mcap")
    r = run(["identify", "armature", str(arm), "-o", str(tmp_path / "arm.png")])
    assert r.exit_code == 0, r.output
    m = re.search(r"frequency_hz\s+([\d.]+) ± [\d.e-]+ Hz", r.stdout)
    assert m and float(m.group(1)) == pytest.approx(RIG.valve.armature_frequency_hz, rel=0.05), r.stdout
    assert png_size(tmp_path / "arm.png") == BODE

    kv = experiment_run("kv").save(tmp_path / "kv.mcap")
    r = run(["identify", "kv", str(kv), "-o", str(tmp_path / "kv.png")])
    assert r.exit_code == 0, r.output
    assert r.stdout.startswith("kv from ") and "bar):" in r.stdout.splitlines()[0]
    m = re.search(r"kv\s+([\d.]+) ± ", r.stdout)
    assert m and float(m.group(1)) == pytest.approx(RIG.valve.kv, rel=0.05)
    assert png_size(tmp_path / "kv.png") == SMALL

    v = [experiment_run("valve", k).save(tmp_path / f"v{k}.mcap") for k in (0, 4)]
    r = run(["identify", "valve", *map(str, v), "-o", str(tmp_path / "valve.pdf")])
    assert r.exit_code == 0, r.output
    assert "v0.mcap: P1 = 0.5 bar" in r.stdout and "v4.mcap: P1 = 1.5 bar" in r.stdout
    onsets = [float(x) for x in re.findall(r"onset_ma\s+([\d.]+) ± [\d.e-]+ mA", r.stdout)]
    assert len(onsets) == 2 and onsets[1] < onsets[0]  # fig. 5: the higher supply opens earlier
    assert len(re.findall(r"ksv\s+[\d.e-]+ ± [\d.e-]+ m\^3/s/V", r.stdout)) == 2
    assert (tmp_path / "valve.pdf").read_bytes().startswith(b"%PDF-")


def test_identify_process_writes_fig7_and_fig8(tmp_path):
    proc = experiment_run("process").save(tmp_path / "proc.mcap")
    r = run(["identify", "process", str(proc), "-o", str(tmp_path / "proc.png")])
    assert r.exit_code == 0, r.output
    m = re.search(r"exponent\s+([\d.]+) ± ", r.stdout)
    assert m and abs(float(m.group(1)) - 0.5) < 0.05  # the square-root law
    assert png_size(tmp_path / "proc.png") == SMALL and png_size(tmp_path / "proc-fig8.png") == SMALL
    assert r.stdout.count("figure written to") == 2


def test_identify_all_writes_a_calibration_with_the_square_root_k(tmp_path):
    """The four shipped identification protocols (about 1 s of simulation), then `identify all` on them."""
    from artmouth.cli import main

    files = []
    for kind in ("kv", "valve", "armature", "process"):
        files.append(tmp_path / f"{kind}.mcap")
        r = CliRunner().invoke(main, ["protocol", "run", f"identify_{kind}.yaml", "-o", str(files[-1]), "--quiet"])
        assert r.exit_code == 0, r.output
    out = tmp_path / "rig.yaml"
    r = run(["identify", "all", *map(str, files), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert r.stdout.splitlines()[0] == f"calibration written to {out}"
    cal = yaml.safe_load(out.read_text())
    k10, k3000 = (float(cal["k_table"][p]["value"]) for p in ("10", "3000"))
    assert k3000 / k10 == pytest.approx(math.sqrt(300), rel=0.25)  # K ~ ri ~ sqrt(Pm0), eq. 17
    assert "K at 3000 Pa" in r.stdout and f"{k3000:.6g} ±" in r.stdout
    for key in ("opening_command_v", "k_at_1pa_kpa_per_v", "k_exponent", "tau_per_k_s_v_per_kpa"):
        assert re.search(rf"^  {key}\s+[\d.e+-]+ ± ", r.stdout, re.M), key
    assert cal["controller"]["k_exponent"]["value"] == pytest.approx(0.5, abs=0.05)
    one_error_line(run(["identify", "all", *map(str, files), "-o", str(out)]), "exists")


# ------------------------------------------------------------------ design experiment
def test_experiment_needs_an_output_and_replaces_only_with_force(tmp_path):
    one_error_line(run(["design", "experiment", "armature"]), "give -o RUN.mcap")
    out = tmp_path / "arm.mcap"
    r = run(["design", "experiment", "armature", "-o", str(out)])
    assert r.exit_code == 0 and f"written to {out}" in r.stdout, r.output
    first = out.read_bytes()
    one_error_line(run(["design", "experiment", "armature", "-o", str(out)]), "exists")
    assert out.read_bytes() == first
    r = run(["design", "experiment", "armature", "-o", str(out), "--force", "--seed", "5"])
    assert r.exit_code == 0, r.output
    assert out.read_bytes() != first  # another seed's noise
    assert [p.name for p in tmp_path.iterdir()] == ["arm.mcap"]  # the forced copy was swapped in
    assert ex.load_run(out).metadata["seed"] == 5  # it reads back, and it is the new run


# ------------------------------------------------------------------ option parsing
def test_points_and_controller_parsing():
    assert parse_points("10,,3000,") == (10.0, 3000.0)  # empty items are skipped
    assert parse_controller("kp=3,ki=700,tf=1e-5") == lin.PIGains(3.0, 700.0, 0.0, 1e-5)
    assert parse_controller("kp=3,ki=700,kd=1e-4,tf=1e-5") == lin.PIGains(3.0, 700.0, 1e-4, 1e-5)
    s = parse_controller("adaptive,beta=0.8")
    assert s.gain_schedule != "fixed" and s.beta == 0.8
    with pytest.raises(ParameterError, match="--controller kp"):
        parse_controller("kp=abc")
    with pytest.raises(ParameterError, match="only with fixed gains"):
        parse_controller("adaptive,kd=1e-4")
    assert design_options.output_context() == (False, ())  # outside a command: no --force, no inputs


@pytest.mark.parametrize("args, needle", [
    (["design", "bode", "--controller", "kp=abc"], "--controller kp = 'abc'"),
    (["design", "bode", "--controller", "adaptive,kd=1e-4"], "only with fixed gains"),
    (["design", "nichols", "--simulate", "--controller", "kp=3,ki=700,kd=1e-4,tf=1e-5"], "--simulate"),
    (["design", "step", "--simulate", "--controller", "kp=3,ki=700,kd=1e-4,tf=1e-5"], "--simulate"),
])
def test_bad_controller_requests_are_one_error_line(tmp_path, args, needle):
    out = tmp_path / "never.png"
    one_error_line(run([*args, "-o", str(out)]), needle)
    assert not out.exists()


def test_figures_close_after_saving(tmp_path):
    before = set(plt.get_fignums())
    assert run(["design", "bode", "--points", "3000", "-o", str(tmp_path / "b.png")]).exit_code == 0
    assert set(plt.get_fignums()) == before  # a long session of commands does not pile up figures
