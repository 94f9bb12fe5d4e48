"""The HTML replay player in a real headless browser (Debian's ``chromium``, driven by Selenium).

It must load, play on its own, and show each frame's time and aircraft count. CI installs
``chromium`` and ``chromium-driver`` and sets ``DECONFLICT_BROWSER_TEST=1``, so there a missing
browser fails the test instead of skipping it.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from deconflict.plots.recorded import load_recorded_episode
from deconflict.plots.replay import save_replay

REQUIRED = os.environ.get("DECONFLICT_BROWSER_TEST") == "1"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


def _browser():
    """A headless Chromium under Selenium, or a skip (a failure where CI requires it)."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        selenium_missing = "selenium is not installed (pip install -e '.[dev]')"
        if REQUIRED:
            pytest.fail(selenium_missing)
        pytest.skip(selenium_missing)
    if not (CHROMIUM and DRIVER):
        missing = "chromium and chromedriver are not installed (apt-get install chromium-driver)"
        if REQUIRED:
            pytest.fail(missing)
        pytest.skip(missing)
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    # The driver's path is given, so Selenium Manager never looks for one on the internet.
    return webdriver.Chrome(service=Service(executable_path=DRIVER), options=options)


def _wait(predicate, timeout_s: float = 20.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError("the page never reached the expected state")


def test_html_player_loads_plays_and_shows_the_aircraft_count(
    recorded: dict[str, Path], tmp_path: Path
) -> None:
    record = load_recorded_episode(recorded["default"], 0)
    out = tmp_path / "replay.html"
    n_frames = save_replay(record, out, every_s=30.0, fps=20, labels=False)
    stride = round(30.0 / record.dt_s)
    want = (~np.isnan(record.xy_m[::stride, :, 0])).sum(axis=1)  # airborne per frame
    assert len(want) == n_frames > 5 and want.max() > 0

    driver = _browser()
    try:
        driver.get(out.as_uri())
        assert driver.title == "replay"
        # Loaded: the first frame is a decoded PNG of the size the frames were drawn at.
        width = _wait(
            lambda: driver.execute_script(
                "const i = document.getElementById('frame'); return i.complete && i.naturalWidth;"
            )
        )
        assert width > 100

        def shown() -> tuple[int, int, int]:
            """(frame index, aircraft count shown, time shown), read in one script so the
            player cannot advance between the three."""
            frame, count, t = driver.execute_script(
                "return [k, document.getElementById('count').textContent,"
                " document.getElementById('time').textContent];"
            )
            match = re.fullmatch(r"(\d+) aircraft airborne", count)
            t_match = re.fullmatch(r"t = (\d+) s", t)
            assert match and t_match, (count, t)
            return int(frame), int(match.group(1)), int(t_match.group(1))

        # Plays on its own: the frame advances, and every frame shown names its own count.
        seen: dict[int, int] = {}
        deadline = time.monotonic() + 20
        while len(seen) < 4 and time.monotonic() < deadline:
            frame, count, t_s = shown()
            seen[frame] = count
            assert t_s == round(record.t_s[frame * stride])
            time.sleep(0.03)
        assert len(seen) >= 4, f"the player did not advance: frames seen {sorted(seen)}"
        assert all(count == want[frame] for frame, count in seen.items()), seen

        # Pause, then the slider picks a frame, and the count follows it.
        driver.find_element("id", "play").click()
        busiest = int(np.argmax(want))
        driver.execute_script(
            "const s = document.getElementById('slider'); s.value = arguments[0];"
            "s.dispatchEvent(new Event('input'));",
            busiest,
        )
        frame, count, _ = shown()
        assert (frame, count) == (busiest, want[busiest])
        time.sleep(0.3)  # paused: it stays there
        assert shown()[0] == busiest
        assert driver.find_element("id", "play").text == "play"
    finally:
        driver.quit()
