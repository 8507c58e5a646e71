"""Makes docs/serve.png: softxenon serve's page in headless Chromium (Debian's chromium and
chromium-driver, selenium), with the help shown and a few keys pressed.

    python tools/serve_screenshot.py [-o docs/serve.png]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--window-size=900,800"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "serve.png"))
    args = parser.parse_args()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    server = subprocess.Popen([sys.executable, "-m", "softxenon", "serve", "--port", "0", "--size", "640x480"],
                              cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        url = server.stdout.readline().split(" at ")[1].split()[0]
        options = webdriver.ChromeOptions()
        options.binary_location = "/usr/bin/chromium"
        for flag in FLAGS + [f"--user-data-dir={tempfile.mkdtemp(prefix='softxenon-chromium-')}"]:
            options.add_argument(flag)
        driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
        try:
            driver.get(url)
            while not driver.execute_script("return window.softxenon.frames"):
                time.sleep(0.1)
            # the diffuse component selected, the help on, the light moved to the right
            # (frames for the rate the page shows)
            ActionChains(driver).key_down("2").key_up("2").key_down("h").key_up("h").perform()
            ActionChains(driver).key_down("l").pause(0.8).key_up("l").perform()
            time.sleep(0.5)
            driver.find_element(By.ID, "view").screenshot(args.output)
        finally:
            driver.quit()
    finally:
        server.terminate()
        server.wait(30)
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
