"""Open the report in headless Chromium and fail on what a reader would see broken.

    .venv/bin/python tools/check_report.py [outputs/table2/index.html] [--pages N] [--screenshot FILE]

Checks ``index.html`` and the local pages it links to (every per-run page by default;
``--pages N``: the first N): each page must load without a console error, an uncaught
script error or a failed request; every ``<img>`` must have loaded (non-zero natural size);
every ``<video>`` must load and decode its first frame (``loadeddata``, with a real size)
within ``--timeout`` seconds. Exit status 0 when all hold, 1 with one line per problem
otherwise, 2 when it cannot run (no Chromium, no playwright).

Needs, once (not part of ``make test``; the script itself installs nothing):

    apt-get install -y chromium                  # Debian's /usr/bin/chromium
    .venv/bin/pip install -e ".[check]"          # playwright's Python client only

Playwright drives the system Chromium (``--chromium``, default /usr/bin/chromium); never run
``playwright install``. Chromium starts with the flags a closed network needs (no background
networking, no component updates) and a fresh profile folder.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from urllib.parse import urldefrag, urlparse

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--autoplay-policy=no-user-gesture-required"]
EXIT_OK, EXIT_PROBLEMS, EXIT_CANNOT = 0, 1, 2

# Resolves once every <video> decoded its first frame or failed, or the timeout passed:
# [{src, ok, why, width, height}]. preload="auto" so that a page's lazy videos load too.
VIDEOS_JS = """
async (timeoutMs) => {
  const videos = Array.from(document.querySelectorAll('video'));
  const one = (v) => new Promise((resolve) => {
    const done = (ok, why) => resolve({src: v.currentSrc || v.src, ok, why, width: v.videoWidth});
    if (v.readyState >= 2) { done(v.videoWidth > 0, 'decoded'); return; }
    const timer = setTimeout(() => done(false, 'timeout (readyState ' + v.readyState + ')'), timeoutMs);
    v.addEventListener('loadeddata', () => { clearTimeout(timer); done(v.videoWidth > 0, 'decoded'); }, {once: true});
    v.addEventListener('error', () => {
      clearTimeout(timer);
      done(false, 'error ' + (v.error ? v.error.code + ' ' + (v.error.message || '') : ''));
    }, {once: true});
    v.preload = 'auto';
    v.load();
  });
  return Promise.all(videos.map(one));
}
"""
IMAGES_JS = """
() => Array.from(document.images).map(i => ({src: i.currentSrc || i.src, ok: i.complete && i.naturalWidth > 0}))
"""
LINKS_JS = "() => Array.from(document.querySelectorAll('a[href]')).map(a => a.href)"


def check_page(page, url: str, timeout_s: float) -> tuple[list[str], list[str]]:
    """(problems, local .html links) of one page."""
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"script error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url} ({r.failure})"))
    response = page.goto(url, wait_until="load", timeout=timeout_s * 1000)
    if response is not None and not response.ok:
        problems.append(f"HTTP {response.status}")
    for img in page.evaluate(IMAGES_JS):
        if not img["ok"]:
            problems.append(f"image not loaded: {img['src']}")
    for video in page.evaluate(VIDEOS_JS, timeout_s * 1000):
        if not video["ok"]:
            problems.append(f"video did not load: {video['src']} ({video['why']})")
    links = []
    for href in page.evaluate(LINKS_JS):
        target, _ = urldefrag(href)
        if urlparse(target).scheme == "file" and target.endswith(".html"):
            links.append(target)
        elif urlparse(target).scheme == "file" and not Path(urlparse(target).path).exists():
            problems.append(f"broken link: {target}")
    return problems, links


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("index", nargs="?", default="outputs/table2/index.html")
    parser.add_argument("--pages", type=int, default=None, help="check at most N linked pages (default: all)")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds a page or a video may take")
    parser.add_argument("--chromium", default=CHROMIUM)
    parser.add_argument("--screenshot", default=None, help="also save a full-page PNG of index.html here")
    args = parser.parse_args(argv)
    index = Path(args.index).resolve()
    if not index.is_file():
        print(f"check_report: {args.index}: no such file (make report writes it)", file=sys.stderr)
        return EXIT_CANNOT
    if not Path(args.chromium).is_file():
        print(f"check_report: {args.chromium}: no Chromium (apt-get install -y chromium)", file=sys.stderr)
        return EXIT_CANNOT
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("check_report: no playwright (.venv/bin/pip install -e \".[check]\")", file=sys.stderr)
        return EXIT_CANNOT

    failures: list[str] = []
    checked = 0
    with tempfile.TemporaryDirectory(prefix="check_report-") as profile, sync_playwright() as pw:
        browser = pw.chromium.launch_persistent_context(profile, executable_path=args.chromium, headless=True,
                                                        args=FLAGS, viewport={"width": 1500, "height": 1000})
        todo, seen = [index.as_uri()], set()
        while todo:
            url = todo.pop(0)
            if url in seen:
                continue
            seen.add(url)
            page = browser.new_page()
            try:
                problems, links = check_page(page, url, args.timeout)
                if url == index.as_uri():
                    if args.screenshot:
                        page.screenshot(path=args.screenshot, full_page=True)
                    pages = [u for u in dict.fromkeys(links) if u != url]
                    todo += pages if args.pages is None else pages[:args.pages]
            except Exception as err:  # a page that cannot even load is one problem, not a crash
                problems, links = [f"{type(err).__name__}: {str(err).splitlines()[0]}"], []
            finally:
                page.close()
            checked += 1
            failures += [f"{Path(urlparse(url).path).name}: {p}" for p in problems]
        browser.close()
    for line in failures:
        print(line)
    print(f"check_report: {checked} page(s) checked, {len(failures)} problem(s)", file=sys.stderr)
    return EXIT_PROBLEMS if failures else EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
