"""Open the built site in a real browser (headless Chromium) and check that its index and gallery
pages show every image they hold, loaded. `make docs-check` runs it after `make docs`.

    .venv/bin/python docs/check_site.py [SITE_DIR] [--browser PATH]

Chromium comes from the system (Debian: `apt install chromium`); without one this exits with
status 2 and says so. The page is driven over the DevTools protocol (websocket-client).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

PAGES = ("index.html", "gallery/index.html", "how-it-works/index.html")
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
# Resolves with [src, loaded] for every <img> once the page has loaded.
IMAGES_LOADED = """new Promise(resolve => {
  const report = () => resolve(Array.from(document.images).map(
      i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0]));
  if (document.readyState === 'complete') report(); else window.addEventListener('load', report);
})"""


def find_browser(given: str | None) -> str | None:
    if given:
        return given if shutil.which(given) or os.path.isfile(given) else None
    return next((path for name in BROWSERS if (path := shutil.which(name))), None)


def start(browser: str, profile: str) -> tuple[subprocess.Popen, int]:
    """A headless browser with the DevTools protocol on a free port; (process, port)."""
    process = subprocess.Popen(
        [
            browser,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--remote-debugging-port=0",
            f"--user-data-dir={profile}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        match = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
        if match:
            return process, int(match.group(1))
    process.kill()
    raise SystemExit("docs-check: the browser did not start its DevTools endpoint within 30 s")


def images_on(port: int, url: str) -> list[tuple[str, bool]]:
    """Every image of the page at `url` and whether it loaded."""
    import websocket

    request = urllib.request.Request(f"http://127.0.0.1:{port}/json/new?{url}", method="PUT")
    target = json.load(urllib.request.urlopen(request, timeout=10))
    socket = websocket.create_connection(target["webSocketDebuggerUrl"], timeout=30)
    try:
        socket.send(
            json.dumps(
                {
                    "id": 1,
                    "method": "Runtime.evaluate",
                    "params": {"expression": IMAGES_LOADED, "awaitPromise": True, "returnByValue": True},
                }
            )
        )
        while True:
            reply = json.loads(socket.recv())
            if reply.get("id") == 1:
                break
    finally:
        socket.close()
    if "exceptionDetails" in reply.get("result", {}):
        raise SystemExit(f"docs-check: {url}: {reply['result']['exceptionDetails']}")
    return [tuple(pair) for pair in reply["result"]["result"]["value"]]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("site", nargs="?", default="site")
    parser.add_argument("--browser")
    args = parser.parse_args(argv)
    browser = find_browser(args.browser)
    if browser is None:
        print("docs-check: no Chromium found (Debian: apt install chromium)", file=sys.stderr)
        return 2
    site = Path(args.site).resolve()
    missing = [page for page in PAGES if not (site / page).is_file()]
    if missing:
        print(f"docs-check: {site} has no {', '.join(missing)}: run make docs first", file=sys.stderr)
        return 2
    failures = []
    with tempfile.TemporaryDirectory() as profile:
        process, port = start(browser, profile)
        try:
            for page in PAGES:
                images = images_on(port, (site / page).as_uri())
                broken = [src for src, loaded in images if not loaded]
                print(f"{page}: {len(images)} images, {len(images) - len(broken)} loaded")
                if not images:
                    failures.append(f"{page}: no images")
                failures += [f"{page}: {src} did not load" for src in broken]
        finally:
            process.kill()
            process.wait()
    for failure in failures:
        print(f"docs-check: {failure}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
