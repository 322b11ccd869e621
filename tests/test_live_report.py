"""`analysis/report.html` opened in a real headless browser (Debian's chromium, over the DevTools protocol).

The analysis of the authors' phase-lock record writes the PNGs and summary.yaml; the report is
written beside them with a run description; chromium loads it from disk, and the page's own DOM
says whether every image decoded and what the summary table holds. A missing chromium fails
with the reason (install it: `apt-get install chromium`, which `make setup` does as root).
"""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest
import websockets
from spinner_lab.analysis.analyze import analyze_session
from spinner_lab.analysis.authors_data import bundled_data_dir
from spinner_lab.report import write_report

pytestmark = [pytest.mark.integration]


def _chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.fail("chromium not found: the report test needs Debian's chromium (`apt-get install chromium`, "
                    "done by `make setup` when run as root)")
    return path


async def _inspect(ws_url: str, page_url: str) -> dict:
    async with websockets.connect(ws_url, max_size=None) as ws:
        ids = iter(range(1, 1000))

        async def call(method: str, **params) -> dict:
            i = next(ids)
            await ws.send(json.dumps({"id": i, "method": method, "params": params}))
            while True:
                reply = json.loads(await asyncio.wait_for(ws.recv(), 30))
                if reply.get("id") == i:
                    return reply.get("result", {})

        await call("Page.enable")
        await call("Page.navigate", url=page_url)
        expr = ("document.readyState === 'complete' ? JSON.stringify({"
                "images: Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]),"
                "rows: Array.from(document.querySelectorAll('table.summary tr')).map(r => r.innerText),"
                "run: (document.querySelector('pre.run') || {}).innerText || ''}) : ''")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            value = (await call("Runtime.evaluate", expression=expr)).get("result", {}).get("value")
            if value:
                return json.loads(value)
            await asyncio.sleep(0.2)
        raise AssertionError(f"{page_url} did not finish loading")


def test_report_opens_in_chromium_with_every_plot_and_the_summary(tmp_path):
    browser = _chromium()
    session = tmp_path / "session"
    (session / "analysis").mkdir(parents=True)
    (session / "run.yaml").write_text("run:\n  name: phase-lock\n  drive: {frequency_hz: 90.0, gamma_g: 1.6}\n")
    csv = bundled_data_dir() / "NonIdenticalTrials" / "phaselock_phase_raw.csv"
    result = analyze_session(csv, session / "analysis")
    report = write_report(session / "analysis")
    assert report == session / "analysis" / "report.html"
    pngs = sorted(p.name for p in (session / "analysis").glob("*.png"))
    assert len(pngs) >= 2
    profile = tmp_path / "profile"
    proc = subprocess.Popen([browser, "--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-port=0",
                             f"--user-data-dir={profile}", "--allow-file-access-from-files", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.is_file() and port_file.read_text().strip()):
            assert proc.poll() is None and time.monotonic() < deadline, "chromium did not start"
            time.sleep(0.2)
        port = int(port_file.read_text().split()[0])
        pages = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10).read())
        target = next(p for p in pages if p.get("type") == "page")
        seen = asyncio.run(_inspect(target["webSocketDebuggerUrl"], Path(report).as_uri()))
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    assert sorted(src for src, _c, _w in seen["images"]) == pngs
    assert all(complete and width > 0 for _s, complete, width in seen["images"]), seen["images"]  # every one decoded
    assert len(seen["rows"]) == 1 + len(result.pairs) and "mean phase" in seen["rows"][0]
    assert result.pairs[0].mode in seen["rows"][1]
    assert "phase-lock" in seen["run"]
