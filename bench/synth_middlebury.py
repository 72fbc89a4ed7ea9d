#!/usr/bin/python3
"""A synthetic scene laid out as a Middlebury 2006 scene, so that the Middlebury path of
bench_planes and the reference tools (../shared/tools/peer_sgbm.py, mbeval.py) can be run and
compared where the real data is absent.

    /usr/bin/python3 bench/synth_middlebury.py [--cli build/apps/stereoplanes] [--out DIR]
        [--scene room] [--texture mixed]

Renders `stereoplanes synth --scene S --texture T` at 320x240 (fx 250 px, 12 cm baseline: every
disparity below 85 px) and writes DIR/middlebury2006/Lampshade1/{view1,view5,disp1,disp5}.png, the
ground truth as 8-bit disparity x 3 (0 = unknown), as Middlebury 2006 stores it. The scene is not
Lampshade1: it only takes its file layout, which both tools know. Then:

    DATA=DIR /usr/bin/python3 ../shared/tools/peer_sgbm.py Lampshade1
    build/bench/bench_planes --runs 1 --speed-only 1 --data DIR

print the same StereoSGBM column (docs/BENCHMARKS.md has the figures). Needs Debian's
python3-opencv and python3-numpy (scripts/install-deps.sh --peers).
"""
import argparse
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np


def read_pfm(path):
    with open(path, "rb") as f:
        header = f.readline().strip()
        channels = 3 if header == b"PF" else 1
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.fromfile(f, "<f4" if scale < 0 else ">f4", w * h * channels)
    a = data.reshape(h, w, channels)[..., 0] if channels == 3 else data.reshape(h, w)
    return np.flipud(a)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cli", default="build/apps/stereoplanes")
    ap.add_argument("--out", default="out/synth_middlebury")
    ap.add_argument("--scene", default="room")
    ap.add_argument("--texture", default="mixed")
    a = ap.parse_args()
    dest = os.path.join(a.out, "middlebury2006", "Lampshade1")
    os.makedirs(dest, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        subprocess.run([a.cli, "synth", "--scene", a.scene, "--texture", a.texture, "--width",
                        "320", "--height", "240", "--fx", "250", "--out", work],
                       check=True, stdout=subprocess.DEVNULL)
        for src, dst in (("disp_left.pfm", "disp1.png"), ("disp_right.pfm", "disp5.png")):
            d = read_pfm(os.path.join(work, src)).astype(np.float64)
            d[~np.isfinite(d)] = 0
            if d.max() * 3 > 255:
                sys.exit(f"synth_middlebury: disparities up to {d.max():.1f} px do not fit 8 bits x 3")
            cv2.imwrite(os.path.join(dest, dst), np.round(d * 3).astype(np.uint8))
        for src, dst in (("left.png", "view1.png"), ("right.png", "view5.png")):
            cv2.imwrite(os.path.join(dest, dst), cv2.imread(os.path.join(work, src)))
    print(f"wrote {dest}")


if __name__ == "__main__":
    main()
