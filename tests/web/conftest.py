"""Browser tests: `npo serve` as a subprocess on a free port, Playwright driving Debian's Chromium.

No browser is downloaded: Chromium is `/usr/bin/chromium` (`.ci/run` installs Debian's package when
it is missing), given to Playwright through ``executable_path``. Without it the browser tests are
skipped on a developer's machine and fail under CI.

``NPO_SCREENSHOTS=docs`` saves the screenshots of the main pages as ``docs/console-*.png`` (the
README shows them); otherwise they go to a temporary folder, so the code that takes them runs too.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from web.serving import ROOT

CHROMIUM = Path(os.environ.get("NPO_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-dev-shm-usage",
]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Chromium for one module: Playwright's sync API keeps an event loop running in the thread while it is
    open, and a later test in the same process that signs a protocol (pyHanko calls asyncio.run) would fail."""
    if not CHROMIUM.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    playwright_api = pytest.importorskip("playwright.sync_api")
    with playwright_api.sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield launched
        launched.close()


@pytest.fixture
def context(browser: Any) -> Iterator[Any]:
    opened = browser.new_context(viewport={"width": 1280, "height": 860}, accept_downloads=True, locale="en-GB")
    opened.set_default_timeout(20_000)
    yield opened
    opened.close()


@pytest.fixture
def page(context: Any) -> Any:
    opened = context.new_page()
    opened.on("dialog", lambda dialog: dialog.accept())
    return opened


@pytest.fixture(scope="session")
def screenshot_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    chosen = os.environ.get("NPO_SCREENSHOTS")
    folder = (ROOT / chosen) if chosen else tmp_path_factory.mktemp("screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@pytest.fixture
def shoot(screenshot_dir: Path) -> Callable[[Any, str], Path]:
    def take(page: Any, name: str) -> Path:
        path = screenshot_dir / f"console-{name}.png"
        page.screenshot(path=str(path), full_page=True)
        return path

    return take
