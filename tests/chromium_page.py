"""A page opened in a real headless browser (Debian's chromium, over the DevTools protocol), for the tests of the
pages the lab writes (a session's report.html, the catalogue's index page).

:func:`inspect_page` loads a file and evaluates a JavaScript expression in it until the expression gives a
non-empty JSON string (e.g. once ``document.readyState`` is complete), and returns it parsed. A missing chromium
fails with the reason (install it: `apt-get install chromium`, which `make setup` does as root).
"""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest
import websockets


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.fail("chromium not found: the page tests need Debian's chromium (`apt-get install chromium`, "
                    "done by `make setup` when run as root)")
    return path


async def _evaluate(ws_url: str, page_url: str, expression: str) -> Any:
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
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            value = (await call("Runtime.evaluate", expression=expression)).get("result", {}).get("value")
            if value:
                return json.loads(value)
            await asyncio.sleep(0.2)
        raise AssertionError(f"{page_url} did not finish loading")


def inspect_page(page: Path, expression: str, profile: Path) -> Any:
    """Open ``page`` in headless chromium (user profile ``profile``) and return ``expression``'s JSON value."""
    proc = subprocess.Popen([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-port=0",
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
        return asyncio.run(_evaluate(target["webSocketDebuggerUrl"], Path(page).resolve().as_uri(), expression))
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
