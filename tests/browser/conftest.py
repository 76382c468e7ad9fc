"""Browser tier: one real headless Chromium for the session, a fresh profile, killed after.

Helpers (real walks, screenshots, pixel masks) live in browser_helpers.py.
"""

from __future__ import annotations

import pytest

from browser_cdp import Browser


@pytest.fixture(scope="session")
def browser(tmp_path_factory):
    b = Browser(tmp_path_factory.mktemp("chromium-profile"))
    try:
        yield b
    finally:
        b.close()
