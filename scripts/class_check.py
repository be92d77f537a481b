"""Drives a class's control page in headless Chromium as a teacher and a student.

Usage: class_check.py TEACHER_URL STUDENT_URL SCREENSHOT.png

The teacher's page starts the run and moves the frequency slider to 200 Hz; the
students' page must watch only (its controls disabled, a request from it answered
403, the run unchanged). Prints "changed at t = T" with the run's time when the page
asked, waits for the run's end, and saves the teacher's page beside the viewer once
the viewer shows the run (the vibratory colour, blue, in the viewer's frame).
"""

import io
import sys
import time

from PIL import Image
from playwright.sync_api import sync_playwright

from browser import blue, launch, share

TIMEOUT_S = 240


def state(page):
    return page.evaluate(
        "async () => (await fetch('api/state' + location.search)).json()"
    )


def wait_for(what, test, timeout=TIMEOUT_S):
    start = time.time()
    while not test():
        if time.time() - start > timeout:
            sys.exit(f"class-check: {what} did not happen in {timeout} s")
        time.sleep(0.2)


def main(teacher_url, student_url, out):
    with sync_playwright() as p:
        browser = launch(p)
        teacher = browser.new_page(viewport={"width": 1400, "height": 850})
        teacher.goto(teacher_url)
        wait_for("the teacher's page", lambda: "teacher" in teacher.inner_text("#who"))
        student = browser.new_page(viewport={"width": 1400, "height": 850})
        student.goto(student_url)
        wait_for("the students' page", lambda: "watching" in student.inner_text("#who"))
        assert student.locator("#start").is_disabled(), "a student can start the run"
        teacher.click("#start")
        wait_for("the start", lambda: state(teacher)["t_s"] > 0.05)
        # The slider, as a hand would leave it.
        slider = teacher.locator('[data-name="exciter_frequency_hz"] input[type=range]')
        slider.evaluate(
            "s => { s.value = 200; s.dispatchEvent(new Event('input')); s.dispatchEvent(new Event('change')); }"
        )
        wait_for("the change", lambda: "200 Hz" in teacher.inner_text("#last"), 30)
        last = teacher.inner_text("#last")
        at = last.rsplit("t = ", 1)[1].split(" ")[0]
        print(f"class-check: the page says '{last}'")
        print(f"class-check: changed at t = {at}")
        # A students' page: its controls are disabled, and a request gets 403.
        assert student.locator('[data-name="exciter_frequency_hz"] input').is_disabled()
        code = student.evaluate(
            """async () => (await fetch('api/command', {method: 'POST',
                 headers: {'Content-Type': 'application/json'},
                 body: JSON.stringify({action: 'set', name: 'exciter_frequency_hz', value: 300})})).status"""
        )
        assert code == 403, f"a request without the token got {code}"
        print("class-check: the students' page watches only (403)")
        # The run to its end, then the picture once the viewer shows the machines.
        wait_for("the run's end", lambda: state(teacher)["ended"])
        start = time.time()
        while True:
            shot = Image.open(io.BytesIO(teacher.screenshot()))
            frame = shot.crop((0, 0, 1400 - 352, 850))
            if share(frame, blue) > 0.002 or time.time() - start > TIMEOUT_S:
                break
            time.sleep(5)
        time.sleep(5)
        teacher.screenshot(path=out)
        after = state(teacher)
        shown = [c["shown"] for c in after["controls"] if c["name"] == "exciter_frequency_hz"]
        assert shown == ["200 Hz"], f"the run shows {shown} after the student's request"
        browser.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3])
