"""The 3D viewer in a real browser: Debian's Chromium, headless, with WebGL on SwiftShader
(software), driven by Playwright. Two tabs get two sessions; a plan in one shows in that
tab's status text only, and the scene is drawn (the canvas is not blank)."""

from __future__ import annotations

import os
import time

import cv2
import numpy as np
import pytest

from app.viewer import ViewerApp, ViewerConfig

CHROMIUM = "/usr/bin/chromium"
# SwiftShader: WebGL without a GPU (viser draws with three.js).
LAUNCH_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
               "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]

pytestmark = pytest.mark.skipif(not os.access(CHROMIUM, os.X_OK),
                                reason=f"Chromium is not installed at {CHROMIUM} (run `make chromium`)")


def _wait_sessions(viewer: ViewerApp, count: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while len(viewer.sessions) < count and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(viewer.sessions) == count


def test_two_tabs_have_their_own_sessions_in_chromium():
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed")
    viewer = ViewerApp(ViewerConfig(port=0, probe_planners=False, stream_speed=8.0)).start()
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
            first, second = browser.new_page(), browser.new_page()
            for page in (first, second):
                page.set_default_timeout(150000)  # software WebGL on two loaded cores: 99 s seen
                page.goto(viewer.urls[0])
                page.get_by_text("Showing straight", exact=False).wait_for()
            _wait_sessions(viewer, 2)

            first.get_by_role("button", name="Plan now").click()
            first.get_by_text("Planned straight", exact=False).wait_for()
            assert second.get_by_text("Planned straight", exact=False).count() == 0
            assert second.get_by_text("Showing straight", exact=False).count() == 1

            canvas = first.locator("canvas").first
            shot = canvas.screenshot()
            if os.environ.get("VIEWER_SCREENSHOT"):  # to look at what the browser drew
                with open(os.environ["VIEWER_SCREENSHOT"], "wb") as out:
                    out.write(shot)
            pixels = cv2.imdecode(np.frombuffer(shot, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]  # BGR -> RGB
            h, w = pixels.shape[:2]
            scene = pixels[h // 4:, : w // 2]  # left of the control panel, below the WebGL notice
            colours = len(np.unique(scene.reshape(-1, 3) // 16, axis=0))
            assert colours > 20, f"the 3D scene looks blank ({colours} colours)"
            browser.close()
        _wait_sessions_gone(viewer)
    finally:
        viewer.stop()


def _wait_sessions_gone(viewer: ViewerApp, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while viewer.sessions and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not viewer.sessions  # closing the tabs ended their sessions
