"""`analysis/report.html` opened in a real headless browser (Debian's chromium, over the DevTools protocol).

The analysis of the authors' phase-lock record writes the PNGs and summary.yaml; the report is
written beside them with a run description; chromium loads it from disk, and the page's own DOM
says whether every image decoded and what the summary table holds. A missing chromium fails
with the reason (install it: `apt-get install chromium`, which `make setup` does as root).
"""

from __future__ import annotations

import pytest
from chromium_page import inspect_page
from spinner_lab.analysis.analyze import analyze_session
from spinner_lab.analysis.authors_data import bundled_data_dir
from spinner_lab.report import write_report

pytestmark = [pytest.mark.integration]


REPORT_STATE = ("document.readyState === 'complete' ? JSON.stringify({"
                "images: Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]),"
                "rows: Array.from(document.querySelectorAll('table.summary tr')).map(r => r.innerText),"
                "run: (document.querySelector('pre.run') || {}).innerText || ''}) : ''")


def test_report_opens_in_chromium_with_every_plot_and_the_summary(tmp_path):
    session = tmp_path / "session"
    (session / "analysis").mkdir(parents=True)
    (session / "run.yaml").write_text("run:\n  name: phase-lock\n  drive: {frequency_hz: 90.0, gamma_g: 1.6}\n")
    csv = bundled_data_dir() / "NonIdenticalTrials" / "phaselock_phase_raw.csv"
    result = analyze_session(csv, session / "analysis")
    report = write_report(session / "analysis")
    assert report == session / "analysis" / "report.html"
    pngs = sorted(p.name for p in (session / "analysis").glob("*.png"))
    assert len(pngs) >= 2
    seen = inspect_page(report, REPORT_STATE, tmp_path / "profile")
    assert sorted(src for src, _c, _w in seen["images"]) == pngs
    assert all(complete and width > 0 for _s, complete, width in seen["images"]), seen["images"]  # every one decoded
    assert len(seen["rows"]) == 1 + len(result.pairs) and "mean phase" in seen["rows"][0]
    assert result.pairs[0].mode in seen["rows"][1]
    assert "phase-lock" in seen["run"]
