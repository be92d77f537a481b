"""Opens a published lesson page in headless Chromium and checks it as a student would.

Usage: publish_check.py URL LESSONS SCREENSHOT.png

The index must list LESSONS lessons, each with a link into the viewer. The link of
"A step in the depth of cut" (a conventional run) must open the viewer on the
recording: the conventional colour (orange, src/viz/layout.rs) must cover part of the
canvas, which the welcome screen does not have. The console must show no error of
ours: the only errors allowed are the viewer's own attempts to reach other sites
(rerun.io's analytics, a Google font), which the page's policy blocks.
The screenshot shows the index beside the lesson in the viewer, once its plots show.
"""

import io
import re
import sys
import time

from PIL import Image
from playwright.sync_api import sync_playwright

from browser import launch, orange, share

MIN_SHARE = 0.001
TIMEOUT_S = 180
LESSON = "A step in the depth of cut."
# Console errors of the pinned viewer reaching other sites, blocked by the policy.
THEIRS = re.compile(
    r"tel\.rerun\.io|fonts\.googleapis\.com|^TypeError: Failed to fetch\b"
)


def main(url, lessons, out):
    errors = []
    with sync_playwright() as p:
        browser = launch(p)
        page = browser.new_page(viewport={"width": 1400, "height": 850})
        page.on(
            "console",
            lambda m: errors.append(m.text) if m.type == "error" else None,
        )
        page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
        page.goto(url)
        cards = page.locator("article.lesson")
        if cards.count() != lessons:
            sys.exit(f"publish-check: the index lists {cards.count()} lessons, not {lessons}")
        titles = [t.strip() for t in page.locator("article.lesson h2").all_inner_texts()]
        print(f"publish-check: the index lists {titles}")
        index = Image.open(io.BytesIO(page.screenshot()))
        link = page.locator("article.lesson", has_text=LESSON).locator("a.open")
        href = link.get_attribute("href")
        print(f"publish-check: opening {href}")
        link.click()
        start = time.time()
        while True:
            time.sleep(5)
            shot = Image.open(io.BytesIO(page.screenshot()))
            conv = share(shot, orange)
            waited = time.time() - start
            print(f"publish-check: {waited:4.0f} s: conventional {conv:.4f}")
            # The machine first; the picture once the plots (the right third) have
            # their lines too, or after the timeout.
            plots = share(shot.crop((int(shot.width * 0.62), 0, shot.width, shot.height)), orange)
            if conv >= MIN_SHARE and (plots >= MIN_SHARE or waited > TIMEOUT_S / 2):
                time.sleep(5)
                shot = Image.open(io.BytesIO(page.screenshot()))
                break
            if waited > TIMEOUT_S:
                shot.save(out)
                sys.exit(f"publish-check: the viewer did not show the lesson in {TIMEOUT_S} s; see {out}")
        # The viewer's page removes its canvas when the viewer panics.
        if page.evaluate("document.getElementById('the_canvas_id') === null"):
            errors.append("the viewer crashed")
        browser.close()
    # The index (its top) beside the viewer, as a teacher would show the page.
    w, h = shot.size
    left = index.crop((250, 0, 1150, h))
    picture = Image.new("RGB", (left.width + w, h), (251, 251, 250))
    picture.paste(left, (0, 0))
    picture.paste(shot, (left.width, 0))
    picture.save(out)
    ours = [e for e in errors if not THEIRS.search(e)]
    if ours:
        sys.exit("publish-check: console errors:\n" + "\n".join(ours))
    print(f"publish-check: {len(errors)} blocked requests of the viewer's own, no error of ours")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3])
