"""index.html in a real browser: headless Chromium renders it offline, every figure loaded, no console errors."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest

from workbench.report import write_report
from workbench.study import load_study, run_study

import study_fakes

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


def _driver(profile: str):
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
    if not (Path(CHROMIUM).exists() and Path(DRIVER).exists()):
        pytest.skip(f"no browser: need chromium and chromedriver (looked for {CHROMIUM} and {DRIVER}); "
                    "install the system packages chromium and chromium-driver")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(DRIVER), options=opts)


def test_index_html_renders_with_every_figure(tmp_path, monkeypatch):
    study_fakes.install(monkeypatch, front=study_fakes.fake_front)
    study_fakes.write_study(tmp_path / "s.toml", duration_s=3.0)
    _, paths = write_report(run_study(load_study(tmp_path / "s.toml"), progress=False), tmp_path / "out")
    n_png = sum(1 for p in paths if p.suffix == ".png")
    profile = tempfile.mkdtemp(prefix="chromium-profile-", dir=tmp_path)
    driver = _driver(profile)
    try:
        driver.set_page_load_timeout(60)
        driver.get((tmp_path / "out" / "index.html").resolve().as_uri())
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight]);")
        title = driver.title
        tables = driver.execute_script("return document.querySelectorAll('td[data-key]').length;")
        errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    finally:
        driver.quit()
    assert title.startswith("tiny")
    assert len(images) == n_png >= 4
    assert all(done and w > 0 and h > 0 for done, w, h in images), images
    assert tables > 0
    assert errors == []
