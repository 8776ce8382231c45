"""Screenshot a page of ``handgrasp view`` as the README shows it (docs/view_*.png).

The page is opened in headless Chromium (Debian's ``chromium``: software WebGL, a 1300 x 850
window) by the harness the view's tests use (tests/browser.py, driven over the DevTools
protocol with ``websocket-client``), once plotly has drawn its canvas; the screenshot is saved
as PNG. Console errors are printed, and make the exit status 1.

    python tools/view_screenshot.py PAGE.html OUT.png
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from browser import chromium_path, load_page  # noqa: E402


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python tools/view_screenshot.py PAGE.html OUT.png", file=sys.stderr)
        return 2
    page, out = Path(argv[0]), Path(argv[1])
    if not page.is_file():
        print(f"view_screenshot: no page {page}", file=sys.stderr)
        return 2
    if chromium_path() is None:
        print("view_screenshot: no Chromium found (apt-get install chromium)", file=sys.stderr)
        return 2
    from PIL import Image

    shot = load_page(page, ready_js="document.querySelector('#grasp canvas') !== null")
    Image.fromarray(shot.screenshot).save(out)
    for e in shot.errors:
        print(f"console error: {e}", file=sys.stderr)
    print(f"wrote {out} ({shot.screenshot.shape[1]} x {shot.screenshot.shape[0]})")
    return 1 if shot.errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
