"""Render report.html in headless Chromium: check that every figure decoded, take a screenshot.

    python -m stewart.reproduce.html_check results/report.html [--screenshot shot.png] [--force]

The screenshot goes beside the report, ``report-screenshot.png`` in the report's folder, unless that
folder is a stewart output (which must hold only what stewart wrote, so that a later ``--out`` may
replace it): then ``--screenshot FILE`` says where, since nothing is written outside what the user
named. Chromium shoots into a private temporary folder; the file is then written whole through
:func:`stewart.io.write_new_file` (never over what it may not replace).

The page sets ``data-images-loaded="<loaded>/<total>"`` on <body> once it has loaded (see
:mod:`stewart.reproduce.document`); Chromium's ``--dump-dom`` shows the DOM after that.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["find_chromium", "check_html", "default_screenshot"]

#: What to say when no Chromium is installed.
NO_CHROMIUM = ("Chromium is not installed (looked for chromium, chromium-browser and google-chrome on PATH); "
               "html_check renders the report in it (Debian: apt-get install chromium)")

# Flags the workplace's probe found necessary as root on a closed network.
_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync",
          "--hide-scrollbars", "--virtual-time-budget=5000"]


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def check_html(html: Path, screenshot: Path, width: int = 1280, height: int = 6000, timeout: float = 120,
               force: bool = False) -> dict:
    """Load ``html`` in headless Chromium; return the image counts and screenshot facts.

    Raises
    ------
    RuntimeError
        If Chromium is not installed or fails.
    """
    exe = find_chromium()
    if exe is None:
        raise RuntimeError(NO_CHROMIUM)
    url = Path(html).resolve().as_uri()
    with tempfile.TemporaryDirectory() as profile:
        taken = Path(profile) / "screenshot.png"
        # One launch does both: loading the report (its plotly animation) is most of Chromium's
        # time, some 10-20 s, and a second launch would load it all again.
        dom = subprocess.run([exe, *_FLAGS, f"--user-data-dir={profile}", "--dump-dom", f"--screenshot={taken}",
                              f"--window-size={width},{height}", url], capture_output=True, text=True, timeout=timeout)
        if dom.returncode != 0 or not taken.exists():
            raise RuntimeError(f"chromium --dump-dom --screenshot failed: {dom.stderr[-500:]}")
        m = re.search(r'data-images-loaded="(\d+)/(\d+)"', dom.stdout)
        data = taken.read_bytes()
    from ..io import write_new_file
    write_new_file(Path(screenshot), data, force, option="--screenshot")
    import matplotlib.image as mpimg
    pixels = mpimg.imread(screenshot)
    return {"images_loaded": int(m.group(1)) if m else 0, "images_total": int(m.group(2)) if m else -1,
            "img_tags": dom.stdout.count("<img "), "screenshot": str(screenshot),
            "screenshot_shape": list(pixels.shape), "screenshot_pixel_std": float(pixels.std())}


def default_screenshot(html: Path) -> Path:
    """Where the screenshot of ``html`` goes without ``--screenshot``: beside the report.

    Raises
    ------
    ValidationError
        When the report's folder is a stewart output folder (it must hold only what stewart wrote):
        ``--screenshot`` must say where.
    """
    from ..errors import ValidationError
    from ..io import is_stewart_output
    html = Path(html).resolve()
    folder = html.parent
    if is_stewart_output(folder):
        raise ValidationError("--screenshot", "<not given>", f"a file to write the screenshot to: {folder} is a "
                              "stewart output folder, which holds only what stewart wrote (a later --out may "
                              "replace it)")
    return folder / f"{html.stem}-screenshot.png"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html", type=Path)
    ap.add_argument("--screenshot", type=Path, default=None,
                    help="where to write the screenshot (a new file); default: beside the report")
    ap.add_argument("--force", action="store_true", help="let the screenshot replace an existing regular file")
    args = ap.parse_args(argv)
    from ..errors import StewartError
    from ..io import check_new_file
    try:
        if find_chromium() is None:  # before anything is written
            raise RuntimeError(NO_CHROMIUM)
        if not args.html.is_file():
            raise RuntimeError(f"{args.html}: no such report file (the HTML report to render)")
        if args.screenshot is None:
            args.screenshot = default_screenshot(args.html)
        check_new_file(args.screenshot, args.force, option="--screenshot")
        res = check_html(args.html, args.screenshot, force=args.force)
    except (StewartError, RuntimeError, OSError, subprocess.TimeoutExpired) as err:
        print(f"error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    print(res)
    ok = res["images_total"] > 0 and res["images_loaded"] == res["images_total"] == res["img_tags"]
    print("all images rendered" if ok else "MISSING IMAGES")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
