"""Opens the vibrogrind web viewer in headless Chromium and checks it shows the run.

Usage: web_check.py URL SCREENSHOT.png

The viewer draws on a canvas, so the check reads pixels: the two modes have their own
colours (conventional orange, vibratory blue; src/viz/layout.rs) in the 3D view and in
the plots, which the welcome screen and an empty viewer do not have. It polls until
both colours cover enough of the page, or fails after three minutes (the wasm compiles
under a software rasterizer, which takes about a minute here).
"""

import io
import sys
import time

from PIL import Image
from playwright.sync_api import sync_playwright

from browser import blue, launch, orange, share

# Share of the page each mode's colour must cover (its wheel, lines and legend). The
# run shows about 0.002 orange and 0.008 blue; the viewer's own orange notice
# ("Software rasterizer") alone is about 0.0003.
MIN_SHARE = 0.001
TIMEOUT_S = 180


def main(url, out):
    with sync_playwright() as p:
        browser = launch(p)
        page = browser.new_page(viewport={"width": 1280, "height": 720})
        page.goto(url)
        start = time.time()
        while True:
            time.sleep(5)
            shot = Image.open(io.BytesIO(page.screenshot()))
            conv, vib = share(shot, orange), share(shot, blue)
            waited = time.time() - start
            print(f"web-check: {waited:4.0f} s: conventional {conv:.4f}, vibratory {vib:.4f}")
            if conv >= MIN_SHARE and vib >= MIN_SHARE:
                # A few more seconds for the plots to settle, then the picture.
                time.sleep(5)
                page.screenshot(path=out)
                break
            if waited > TIMEOUT_S:
                page.screenshot(path=out)
                sys.exit(f"web-check: the viewer did not show the run in {TIMEOUT_S} s; see {out}")
        browser.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
