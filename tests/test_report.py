"""coast-z3 report on a small fixed results file: the figures exist and are drawn, the tables
say what the rows say, and the HTML page shows its images in a real headless browser."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from coast_z3.cli import main

FIXTURE = Path(__file__).parent / "fixtures" / "bench" / "results.jsonl"
pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    shutil.copy(FIXTURE, run / "results.jsonl")
    assert main(["report", str(run)]) == 0
    return run / "report"


def test_the_report_writes_figures_and_tables(report):
    png, svg = report / "toy.png", report / "toy.svg"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    for label in ("coast+fd", "incremental", "viz-coast[reference]", "viz-coast"):
        assert label in text  # every method is a line of the legend (svg.fonttype none)
    md = (report / "report.md").read_text()
    assert "![toy](toy.png)" in md and "## VLM comparison" in md
    assert "| toy | viz-coast[reference] | 6/6 | 100% | 0.0 |" in md
    # model-b's second trial has an unsolved problem: half its trials succeed
    assert re.search(r"\| toy \| viz-coast \| model-a \| 2 \| 100% \|", md)
    assert re.search(r"\| toy \| viz-coast \| model-b \| 2 \| 50% \|", md)
    # the baselines' planning time over viz-coast's, per size; coast+fd is the slower here
    ratios = md[md.index("Planning time over viz-coast's"):md.index("## VLM comparison")]
    fd_column = ratios.splitlines()[2].split(" | ").index("coast+fd")
    assert all(float(line.split(" | ")[fd_column].rstrip("x")) > 1
               for line in ratios.splitlines()[4:] if line.startswith("| "))
    page = (report / "report.html").read_text()
    assert '<img src="toy.png"' in page and 'href="toy.svg"' in page


def test_figures_are_the_same_files_when_drawn_again(report, tmp_path):
    shutil.copy(FIXTURE, tmp_path / "results.jsonl")
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "toy.svg").read_bytes() == (report / "toy.svg").read_bytes()


def test_report_of_a_folder_without_rows_is_bad_input(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "holds no results.jsonl" in capsys.readouterr().err
    row = json.loads(FIXTURE.read_text().splitlines()[0])
    del row["success"]
    (tmp_path / "results.jsonl").write_text(json.dumps(row) + "\n")
    assert main(["report", str(tmp_path)]) == 2
    assert "row 1 does not fit the schema: missing success" in capsys.readouterr().err


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser") or \
        shutil.which("google-chrome")


#: written into the page under test: each image's natural width, once the page has loaded
_PROBE = ('<script>window.addEventListener("load", () => {for (const i of document.images)'
          ' {i.setAttribute("data-natural-width", i.naturalWidth)}'
          ' document.body.setAttribute("data-probed", "yes")});</script>')


def _widths(page: Path) -> list[int]:
    probe = page.with_name("probe-" + page.name)
    probe.write_text(page.read_text().replace("</body>", _PROBE + "</body>"))
    browser = _chromium()
    assert browser is not None
    done = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                           "--allow-file-access-from-files", "--virtual-time-budget=5000",
                           "--dump-dom", probe.as_uri()],
                          capture_output=True, text=True, timeout=120, check=False)
    assert 'data-probed="yes"' in done.stdout, done.stderr[-2000:]
    return [int(w) for w in re.findall(r'data-natural-width="(\d+)"', done.stdout)]


@pytest.mark.skipif(_chromium() is None and not os.environ.get("CI"),
                    reason="no headless chromium here (.ci/run installs it)")
def test_the_html_page_shows_its_figures_in_a_browser(report, tmp_path):
    widths = _widths(report / "report.html")
    assert widths and all(w > 1000 for w in widths)  # 13.5 in at 110 dpi: 1485 px
    # the probe can fail: the same page with its image missing reads width 0
    broken = tmp_path / "broken"
    shutil.copytree(report, broken)
    (broken / "toy.png").unlink()
    assert _widths(broken / "report.html") == [0]
