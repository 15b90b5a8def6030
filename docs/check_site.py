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
# [src, loaded] for every <img> of the page.
IMAGES_LOADED = """Array.from(document.images).map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0])"""
# Resolves once the page has loaded.
PAGE_LOADED = """new Promise(done =>
  document.readyState === 'complete' ? done() : addEventListener('load', () => done()))"""


def find_browser(given: str | None) -> str | None:
    if given:
        return given if shutil.which(given) or os.path.isfile(given) else None
    return next((path for name in BROWSERS if (path := shutil.which(name))), None)


def start(browser: str, profile: str, *flags: str) -> tuple[subprocess.Popen, int]:
    """A headless browser with the DevTools protocol on a free port, and any further `flags`;
    (process, port)."""
    process = subprocess.Popen(
        [
            browser,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            *flags,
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


class Page:
    """A new page of the browser at `port`, driven over the DevTools protocol."""

    def __init__(self, port: int):
        import websocket

        request = urllib.request.Request(f"http://127.0.0.1:{port}/json/new?about:blank", method="PUT")
        target = json.load(urllib.request.urlopen(request, timeout=10))
        self.socket = websocket.create_connection(target["webSocketDebuggerUrl"], timeout=30)
        self.next_id = 0

    def call(self, method: str, **params) -> dict:
        """The result of one protocol command; RuntimeError with the browser's error."""
        self.next_id += 1
        self.socket.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            reply = json.loads(self.socket.recv())
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def evaluate(self, expression: str):
        """The value of a JavaScript expression (a promise awaited); RuntimeError if it throws."""
        result = self.call("Runtime.evaluate", expression=expression, awaitPromise=True, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(str(result["exceptionDetails"]))
        return result["result"].get("value")

    def goto(self, url: str) -> None:
        """Navigate to `url` and wait for its load event. (A target opened at a URL may still show
        about:blank, complete and empty, for a moment: navigating from one commits first.)"""
        self.call("Page.navigate", url=url)
        self.evaluate(PAGE_LOADED)

    def close(self) -> None:
        self.socket.close()


def images_on(port: int, url: str) -> list[tuple[str, bool]]:
    """Every image of the page at `url` and whether it loaded."""
    page = Page(port)
    try:
        page.goto(url)
        return [tuple(pair) for pair in page.evaluate(IMAGES_LOADED)]
    except RuntimeError as exc:
        raise SystemExit(f"docs-check: {url}: {exc}") from None
    finally:
        page.close()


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
