"""Screenshots of the HTML reports for docs/report.md, taken by headless Chromium offline.

It runs ``mtvideo process`` on the example clip with its zones file (self-calibrated: no camera
file, so the camera section shows the estimate and its uncertainty), then on a folder holding
two copies of the clip, opens ``campus_walk.report.html`` and the folder's ``report.html`` in
Chromium (Debian's ``chromium`` package) with the network off, and writes the two PNGs, cropped
to the page and halved, into docs/img/.

    python scripts/report_screenshots.py [--poses FILE] [--out docs/img]

``--poses`` takes a ``mtvideo poses`` file of the clip instead of running YOLO11n-pose.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "examples" / "campus_walk.mp4"
ZONES = ROOT / "examples" / "campus_walk.zones.json"
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--no-first-run", "--hide-scrollbars",
)  # fmt: skip
WIDTH, HEIGHT = 1100, 4000


def mtvideo(*args: str) -> None:
    """Run the CLI of the interpreter running this script."""
    subprocess.run([sys.executable, "-m", "mtvideo", "-q", *args], check=True)


def screenshot(page: Path, png: Path) -> None:
    """Chromium's screenshot of ``page``, cropped below the last non-white row and halved."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("chromium not found: apt-get install -y chromium")
    with tempfile.TemporaryDirectory() as profile:
        raw = Path(profile) / "raw.png"
        subprocess.run(
            [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}/user",
             f"--screenshot={raw}", f"--window-size={WIDTH},{HEIGHT}", page.as_uri()],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        image = cv2.imread(str(raw))
    used = np.flatnonzero((image < 250).any(axis=(1, 2)))
    image = image[: int(used.max()) + 24] if len(used) else image
    small = cv2.resize(image, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    png.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(png), small, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"{png}: {small.shape[1]}×{small.shape[0]}, {png.stat().st_size // 1024} KiB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=Path, help="a `mtvideo poses` file of the clip")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    args = parser.parse_args()
    poses = ["--poses", str(args.poses)] if args.poses else ["--pose", "yolo"]
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        single = work / "single"
        mtvideo("process", str(CLIP), "-o", str(single), "--zones", str(ZONES), "--no-video",
                *poses)  # fmt: skip
        screenshot(single / "campus_walk.report.html", args.out / "report_video.png")
        videos = work / "videos"
        videos.mkdir()
        for name in ("campus_walk_north.mp4", "campus_walk_south.mp4"):
            shutil.copy(CLIP, videos / name)
        folder = work / "folder"
        mtvideo("process", str(videos), "-o", str(folder), "--zones", str(ZONES), "--no-video",
                "--jobs", "1", *poses)  # fmt: skip
        screenshot(folder / "report.html", args.out / "report_folder.png")


if __name__ == "__main__":
    main()
