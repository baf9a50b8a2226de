"""``artmouth report compare|transition|spectrogram``: outputs and bad input."""

from __future__ import annotations

import json
import re

import click
import pytest
from click.testing import CliRunner

from artmouth.cli import ArtmouthGroup
from artmouth.commands.report import report, reproduce


def invoke(*args):
    return CliRunner().invoke(report, [str(a) for a in args])


def one_error_line(res, *needles):
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    for n in needles:
        assert n in lines[0], lines[0]
    assert "Traceback" not in res.output
    return lines[0]


def test_compare_writes_html_pdf_json(synthetic_pair, tmp_path):
    out, pdf, js = tmp_path / "r.html", tmp_path / "r.pdf", tmp_path / "r.json"
    res = invoke("compare", *synthetic_pair, "-o", out, "--pdf", pdf, "--json", js)
    assert res.exit_code == 0, res.output
    assert "straight - chamfered 1<->2 width: -1.5" in res.output
    text = out.read_text()
    assert 'id="thresholds"' in text and 'id="differences"' in text and 'id="regulation"' in text
    assert 'id="metadata"' in text and 'id="whistle-tones"' in text
    imgs = re.findall(r'<img [^>]*src="([^"]+)"', text)
    assert len(imgs) == 3 and all(s.startswith("data:image/png;base64,iVBOR") for s in imgs)
    assert not re.search(r'(src|href)="(https?:|//)', text)  # readable offline
    assert "@media print" in text
    assert pdf.read_bytes().startswith(b"%PDF") and pdf.stat().st_size > 20_000
    d = json.loads(js.read_text())
    assert d["reference"] == "chamfered"
    widths = {r["metadata"]["run"]: next(p["width"] for p in r["pairs"] if p["pair"] == "1<->2")
              for r in d["runs"]}
    assert widths["chamfered"] == pytest.approx(2.0, abs=0.07)
    assert widths["straight"] == pytest.approx(0.5, abs=0.07)


def test_threshold_table_rows(report_html):
    text = report_html.read_text()
    table = re.search(r'<table id="thresholds">(.*?)</table>', text, re.S).group(1)
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", table, re.S)[1:]
    rc = [r for r in rows if "regime change" in r]
    assert len(rc) == 2
    cells = re.findall(r"<td[^>]*>(.*?)</td>", rc[0])
    assert cells[0] == "chamfered"
    up, u_up = (float(x) for x in cells[2].split(" &plusmn; "))
    down = float(cells[4].split(" &plusmn; ")[0])
    width = float(cells[6].split(" &plusmn; ")[0])
    assert up == pytest.approx(10.6, abs=0.05) and down == pytest.approx(8.6, abs=0.05)
    assert width == pytest.approx(up - down, abs=2e-3) and 0 < u_up < 0.05


def test_mixed_fingerings(synthetic_pair, synthetic_eb, tmp_path):
    res = invoke("compare", synthetic_pair[0], synthetic_eb, "-o", tmp_path / "m.html")
    one_error_line(res, str(synthetic_eb), "fingering Eb5", "--allow-mixed")
    assert not (tmp_path / "m.html").exists()
    res = invoke("compare", synthetic_pair[0], synthetic_eb, "-o", tmp_path / "m.html", "--allow-mixed")
    assert res.exit_code == 0, res.output
    assert "Mixed instruments compared on request" in (tmp_path / "m.html").read_text()


def test_run_without_acoustic_data(synthetic_pair, silent_run, tmp_path):
    res = invoke("compare", synthetic_pair[0], silent_run, "-o", tmp_path / "s.html")
    one_error_line(res, str(silent_run), "no acoustic data")
    res = invoke("transition", silent_run, "-o", tmp_path / "s.png")
    one_error_line(res, str(silent_run), "no acoustic data")


@pytest.mark.parametrize("target,why", [("missing_dir/r.html", "cannot write"), ("DIR", "is a directory"),
                                        ("/proc/artmouth-report.html", "cannot write")])
def test_unwritable_output(synthetic_pair, tmp_path, target, why):
    out = tmp_path if target == "DIR" else tmp_path / target
    res = invoke("compare", *synthetic_pair, "-o", out)
    one_error_line(res, why, str(out))
    res = invoke("compare", *synthetic_pair, "-o", tmp_path / "ok.html", "--pdf", tmp_path / "no" / "r.pdf")
    one_error_line(res, "cannot write", "r.pdf")


def test_missing_run_and_bad_suffix(synthetic_pair, tmp_path):
    one_error_line(invoke("compare", tmp_path / "ghost.mcap", "-o", tmp_path / "g.html"), "ghost.mcap", "not found")
    one_error_line(invoke("compare", *synthetic_pair, "-o", tmp_path / "r.txt"), ".html")
    one_error_line(invoke("transition", synthetic_pair[0], "-o", tmp_path / "f.jpg"), ".png, .pdf or .svg")
    one_error_line(invoke("compare", "-o", tmp_path / "r.html"), "RUNS")
    one_error_line(invoke("nosuch"), "nosuch")


@pytest.mark.parametrize("kind", ["transition", "spectrogram"])
@pytest.mark.parametrize("suffix,magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_single_figures(synthetic_pair, tmp_path, kind, suffix, magic):
    out = tmp_path / f"fig{suffix}"
    res = invoke(kind, synthetic_pair[0], "-o", out)
    assert res.exit_code == 0, res.output
    data = out.read_bytes()
    assert data.startswith(magic) and len(data) > 5000
    if suffix == ".svg":
        assert b"<svg" in data[:2000]


def test_under_the_main_group(synthetic_pair, silent_run, tmp_path):
    """Registered in artmouth's main group, the errors are still one line and exit 2."""

    @click.group(cls=ArtmouthGroup)
    def main():
        pass

    main.add_command(report)
    main.add_command(reproduce)
    r = CliRunner().invoke(main, ["report", "compare", str(synthetic_pair[0]), str(silent_run), "-o",
                                  str(tmp_path / "x.html")])
    one_error_line(r, "silent.mcap", "no acoustic data")
    r = CliRunner().invoke(main, ["report", "transition", str(synthetic_pair[0]), "-o", str(tmp_path / "t.svg")])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["reproduce", "--help"])
    assert r.exit_code == 0 and "claims" in r.output
