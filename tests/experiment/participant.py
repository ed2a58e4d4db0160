"""A scripted participant: takes a dynmodel jsPsych study in headless Chromium (Selenium)."""

from __future__ import annotations

import functools
import http.server
import shutil
import threading
import time
from contextlib import contextmanager
from pathlib import Path

CHROMEDRIVER = "/usr/bin/chromedriver"


def available() -> bool:
    return bool(shutil.which("chromium")) and Path(CHROMEDRIVER).exists()


@contextmanager
def serve(folder: Path):
    """Serve ``folder`` over HTTP on loopback (as Pavlovia or JATOS would); yield its base URL."""
    handler = functools.partial(_QuietHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@contextmanager
def browser(downloads: Path, width: int = 1024, height: int = 768):
    """A headless Chromium that saves downloads into ``downloads`` and autoplays media."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--no-first-run", "--disable-background-networking", "--disable-component-update",
                 "--autoplay-policy=no-user-gesture-required", "--mute-audio", f"--window-size={width},{height}"):
        options.add_argument(flag)
    options.add_experimental_option("prefs", {"download.default_directory": str(downloads),
                                              "download.prompt_for_download": False})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)})
    try:
        yield driver
    finally:
        driver.quit()


def wait_for_downloads(folder: Path, n: int, timeout: float = 30.0) -> list[Path]:
    """The ``n`` finished ratings downloads in ``folder`` (Chromium writes ``.crdownload`` first)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        done = sorted(folder.glob("ratings_*.csv"))
        if len(done) >= n and not list(folder.glob("*.crdownload")):
            return done
        time.sleep(0.1)
    raise TimeoutError(f"{n} downloads expected in {folder}, found {sorted(p.name for p in folder.iterdir())}")


def _gone(element) -> bool:
    from selenium.common.exceptions import StaleElementReferenceException

    try:
        element.is_enabled()
        return False
    except StaleElementReferenceException:
        return True


def _wait(driver, find, timeout=30.0, what="element"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = find()
        if found:
            return found
        time.sleep(0.05)
    raise TimeoutError(f"no {what} after {timeout} s; page: {driver.page_source[:2000]}")


def _click_button(driver, text=None):
    from selenium.webdriver.common.by import By

    def ready():
        for b in driver.find_elements(By.CSS_SELECTOR, "#jspsych-content button, .jspsych-content button"):
            if b.is_enabled() and b.is_displayed() and (text is None or b.text.strip() == str(text)):
                return b
        return None

    button = _wait(driver, ready, what=f"enabled button {text!r}")
    button.click()


def take_study(driver, url: str, rate, screenshots: Path | None = None, max_trials: int = 100,
               type_participant: str | None = None) -> dict:
    """Take the study at ``url``: consent, instructions, every video (watched to its end) and check.

    ``rate(info) -> answer`` is called with the trial's ``stimulus_id`` (from the video's file
    name); attention checks are answered correctly. Returns what was seen.
    """
    from selenium.webdriver.common.by import By

    seen = {"videos": [], "checks": 0, "played": []}
    driver.get(url)
    shot = (lambda name: driver.save_screenshot(str(screenshots / name))) if screenshots else (lambda name: None)
    _wait(driver, lambda: driver.find_elements(By.ID, "dm-consent"), what="consent page")
    shot("1_consent.png")
    _click_button(driver, "I agree to take part")
    if type_participant is not None:  # no ?participant= in the link: the study asks
        box = _wait(driver, lambda: driver.find_elements(By.ID, "dm-participant-input"), what="participant box")[0]
        box.send_keys(type_participant)
        _click_button(driver, "Continue")
    _wait(driver, lambda: driver.find_elements(By.ID, "dm-instructions"), what="instructions page")
    shot("2_instructions.png")
    _click_button(driver, "Start")
    for _ in range(max_trials):
        page = _wait(driver, lambda: driver.find_elements(By.CSS_SELECTOR, "video, .dm-attention, #dm-end"),
                     what="trial or end page")[0]
        if page.get_attribute("id") == "dm-end":
            break
        if page.tag_name == "video":
            stimulus = Path(driver.execute_script("return arguments[0].currentSrc", page)).stem
            if not seen["videos"]:
                time.sleep(0.3)
                shot("3_video_playing.png")
            answer = rate(stimulus) if len(seen["videos"]) else _first(rate, stimulus, driver, shot)
            _wait(driver, lambda: all(b.is_enabled() for b in driver.find_elements(By.CSS_SELECTOR, "#jspsych-content button")),
                  what="answer buttons enabled at the video's end")
            played = driver.execute_script(
                "var v = arguments[0]; return {ended: v.ended, decoded: v.videoWidth > 0 && v.readyState >= 2, "
                "time: v.currentTime, duration: v.duration};", page)
            _click_button(driver, answer)
            _wait(driver, lambda: _gone(page), what="the next page")  # never read a trial twice
            seen["videos"].append(stimulus)
            seen["played"].append(played)
        else:
            if not seen["checks"]:
                shot("4_attention_check.png")
            _click_button(driver, page.get_attribute("data-target"))
            _wait(driver, lambda: _gone(page), what="the next page")
            seen["checks"] += 1
    _wait(driver, lambda: driver.execute_script("return window.DYNMODEL_RATINGS_CSV || null"), what="ratings CSV")
    shot("5_end.png")
    seen["csv"] = driver.execute_script("return window.DYNMODEL_RATINGS_CSV")
    return seen


def _first(rate, stimulus, driver, shot):
    """The first video: wait until the buttons are enabled (the video has ended) and show it."""
    from selenium.webdriver.common.by import By

    _wait(driver, lambda: all(b.is_enabled() for b in driver.find_elements(By.CSS_SELECTOR, "#jspsych-content button"))
          and driver.find_elements(By.CSS_SELECTOR, "#jspsych-content button"), what="enabled answer buttons")
    shot("3b_video_ended.png")
    return rate(stimulus)
