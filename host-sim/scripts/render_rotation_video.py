#!/usr/bin/env python3
"""A test video for make_tracks.py: a rotation-only view of a textured sphere.

    python3 render_rotation_video.py REC ORIENTATIONS.csv OUT.avi

REC is a dataset directory (its camera.toml gives width, height, fx, fy, cx, cy);
ORIENTATIONS.csv is `gyrowarp replay REC --fusion gyro --no-rest-bias --out FILE`
(frame,t,qw,qx,qy,qz: R_wc per frame). Each frame shows, at pixel u, the texture in the
world direction R_wc K⁻¹ u (global shutter, no lens: state readout_time = 0 and no
distortion in camera.toml), so the tracks make_tracks.py finds in it must agree with
the gyro through `gyrowarp lab residuals` to the tracker's precision. The video's
times start at 0; state the recording's first frame time as time_offset, or let
`lab fit --add time_offset` find it. Requires: pip install opencv-python-headless numpy.
"""
import csv
import sys
import tomllib

import cv2
import numpy as np

if len(sys.argv) != 4:
    sys.exit(__doc__)
rec, qcsv, out = sys.argv[1:4]
cam = tomllib.load(open(f"{rec}/camera.toml", "rb"))
W, H, fx, fy, cx, cy = cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"]
rng = np.random.default_rng(1)
TW, TH = 4096, 2048
tex = (rng.random((TH // 8, TW // 8)) * 255).astype(np.uint8)
tex = cv2.resize(tex, (TW, TH), interpolation=cv2.INTER_NEAREST)
tex = cv2.GaussianBlur(tex, (0, 0), 2.0)
xs, ys = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
rays = np.stack([(xs - cx) / fx, (ys - cy) / fy, np.ones_like(xs)], -1)
vw = cv2.VideoWriter(out, cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (W, H), False)
for row in csv.DictReader(open(qcsv)):
    w, x, y, z = (float(row[k]) for k in ("qw", "qx", "qy", "qz"))
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    d = rays @ R.T
    lon = np.arctan2(d[..., 1], d[..., 0])
    lat = np.arcsin(d[..., 2] / np.linalg.norm(d, axis=-1))
    mx = ((lon + np.pi) / (2 * np.pi) * TW).astype(np.float32)
    my = ((np.pi / 2 - lat) / np.pi * TH).astype(np.float32)
    vw.write(cv2.remap(tex, mx, my, cv2.INTER_CUBIC, borderMode=cv2.BORDER_WRAP))
vw.release()
