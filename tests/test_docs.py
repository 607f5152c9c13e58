"""The documentation site builds with warnings as errors, and renders in a browser.

``mkdocs build --strict`` (mkdocs.yml: every page in the nav, every link and anchor checked,
the API reference generated from the docstrings) into a scratch folder; then the site served
on localhost and opened in headless Chromium (Debian's package: ``.ci/run`` installs it where
missing): its home page and one API reference page render, every image they show is fetched
and served, and every link they hold resolves (a page of the site, its anchor on that page).
Screenshots of both pages are kept as test artefacts (``build/test-artifacts/`` or
``$HEAVE_GYM_ARTIFACTS``).
"""

from __future__ import annotations

import functools
import html.parser
import http.server
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit

import pytest

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = Path(os.environ.get("HEAVE_GYM_ARTIFACTS", ROOT / "build" / "test-artifacts"))
#: the pages opened in the browser: the home page and one API reference page
OPENED = {"home": "", "api": "api/"}
#: Chromium's options for a headless run on a machine with no network
HEADLESS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--hide-scrollbars"]  # fmt: skip


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(out)], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    return out


def test_the_site_builds_with_every_page_and_the_committed_figures(site: Path) -> None:
    pages = sorted(p.stem for p in (ROOT / "docs").glob("*.md"))
    for page in pages:
        built = site / ("index.html" if page == "index" else f"{page}/index.html")
        assert built.is_file(), f"docs/{page}.md has no page in the site"
    assert (site / "baselines/results/faults/faults.png").is_file()
    api = (site / "api/index.html").read_text(encoding="utf-8")
    assert "heave_gym.env.HeaveCompEnv" in api and "Observation Space" in api


class _Log(http.server.SimpleHTTPRequestHandler):
    """Serves the site and records each request's path and status."""

    seen: list[tuple[str, int]]

    def log_request(self, code: int | str = "-", size: int | str = "-") -> None:
        self.seen.append((unquote(urlsplit(self.path).path), int(code)))

    def log_message(self, format: str, *args: object) -> None:
        pass


class _Tags(html.parser.HTMLParser):
    """The images' sources, the links' targets and the element ids of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "img" and a.get("src"):
            self.images.append(a["src"])
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])


def _tags(text: str) -> _Tags:
    tags = _Tags()
    tags.feed(text)
    return tags


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    return found


def test_the_site_renders_in_chromium_with_its_images_and_links(site: Path, tmp_path) -> None:
    browser = _chromium()
    _Log.seen = []
    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(_Log, directory=str(site))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}/"
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    try:
        for name, page in OPENED.items():
            url, shot = base + page, ARTIFACTS / f"site-{name}.png"
            _Log.seen.clear()
            run = [browser, *HEADLESS, f"--user-data-dir={tmp_path / name}"]
            dom = subprocess.run([*run, "--dump-dom", url], capture_output=True, text=True,
                                 timeout=120).stdout  # fmt: skip
            subprocess.run([*run, f"--screenshot={shot}", "--window-size=1280,1400", url],
                           capture_output=True, timeout=120)  # fmt: skip
            assert shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
            served: dict[str, set[int]] = {}  # path: the statuses it was answered with
            for path, code in _Log.seen:
                served.setdefault(path, set()).add(code)
            tags = _tags(dom)
            assert "heave-gym" in dom and tags.links, f"{name}: the page did not render"
            for src in tags.images:  # fetched by the browser (then from its cache), and there
                path = unquote(urlsplit(urljoin(url, src)).path)
                status = served.get(path, set())
                assert 200 in status, f"{name}: image {src} not served ({status or 'unasked'})"
            _check_links(site, url, base, tags)
    finally:
        server.shutdown()


def _check_links(site: Path, url: str, base: str, tags: _Tags) -> None:
    """Every link of the page within the site is a built file, with its anchor there."""
    for href in tags.links:
        target = urljoin(url, href)
        if not target.startswith(base):
            continue  # outside the site (none here: the site is offline)
        parts = urlsplit(target)
        rel = unquote(parts.path)[1:]
        file = site / rel / "index.html" if rel.endswith("/") or not rel else site / rel
        assert file.is_file(), f"{url}: link {href} names no page of the site"
        if parts.fragment and file.suffix == ".html":
            ids = tags.ids if target.split("#")[0] == url else _tags(file.read_text()).ids
            assert parts.fragment in ids, f"{url}: link {href}: no anchor {parts.fragment!r}"
