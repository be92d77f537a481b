"""What the browser checks share: Debian's Chromium under Playwright with the software
renderer, and the two modes' colours (src/viz/layout.rs) read off a screenshot."""

BROWSER_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
]


def launch(p):
    """Debian's Chromium, rendering in software."""
    return p.chromium.launch(executable_path="/usr/bin/chromium", args=BROWSER_ARGS)


def orange(p):
    """The conventional colour (230, 120, 20), shaded or not."""
    r, g, b = p
    return r > 150 and r - b > 100 and r > g + 40


def blue(p):
    """The vibratory colour (30, 120, 220), shaded or not."""
    r, g, b = p
    return b > 150 and b - r > 100 and b > g + 40


def share(image, test):
    """Share of the image's pixels that pass `test`."""
    small = image.convert("RGB").resize((640, 360))
    pixels = list(small.get_flattened_data())
    return sum(1 for p in pixels if test(p)) / len(pixels)
