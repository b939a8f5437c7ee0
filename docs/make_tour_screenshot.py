"""The README's Meshcat screenshot: a page written by `drake-place show starter --html FILE`,
opened in headless Chromium (offline), seen from a fixed camera, saved as a PNG.

Usage: python docs/make_tour_screenshot.py out/starter.html docs/images/meshcat_starter.png
"""

import sys
from pathlib import Path

from drake_place.visualization.headless_browser import HeadlessChromium

page, out = Path(sys.argv[1]).resolve(), Path(sys.argv[2])
count = "(() => { let n = 0; viewer.scene.traverse(o => { if (o.isMesh) n++; }); return n; })()"
# Meshcat's three.js frame is y-up: a Drake point (x, y, z) is (x, z, -y) there.
camera = """(() => {
  viewer.handle_command({type: "set_property", path: "/Cameras/default/rotated/<object>",
                         property: "position", value: [1.55, 1.25, 1.35]});
  viewer.handle_command({type: "set_target", value: [0.45, 0.7, 0.05]});
  return true; })()"""
with HeadlessChromium(window_size=(800, 480), offline=True) as browser:
    browser.Open(page.as_uri())
    browser.WaitFor(f"!!(window.viewer && viewer.scene) && {count} > 20", timeout_s=60)
    browser.Evaluate(camera)
    browser.Evaluate("new Promise(d => setTimeout(d, 800))")
    browser.Evaluate("new Promise(d => requestAnimationFrame(() => requestAnimationFrame(d)))")
    out.write_bytes(browser.Screenshot())
print(f"wrote {out}")
