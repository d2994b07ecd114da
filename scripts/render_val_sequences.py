#!/usr/bin/python3
"""Renders HPatches-layout viewpoint sequences from photographs, for model selection.

Each sequence is a reference view (1.ppm) of a photograph and five views (2.ppm .. 6.ppm) of
the same plane seen by a camera that orbits the plane's centre by growing out-of-plane angles
(default 15, 25, 35, 45, 55 degrees about a random in-plane axis), with a random zoom and
in-plane rotation and independent photometric changes; H_1_k maps reference pixels to view-k
pixels (HPatches convention), so `dfslam_descbench --hpatches OUT` evaluates on them.

Use it on the photographs HELD OUT from training (dfslam_make_patches --val-sources), so that
model selection can look at homography estimation on strong viewpoint changes without touching
the benchmark images (graf, /work/shared/data/hpatches_subset). docs/training.md, section 3b.

  /usr/bin/python3 scripts/render_val_sequences.py --images DIR --names a,b,c --out OUT \\
      [--sequences-per-image 2] [--angles 15,25,35,45,55] [--seed 1]
"""

import argparse
import math
import os

import cv2
import numpy as np


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--images", required=True, help="folder of photographs (<name>.png)")
    p.add_argument("--names", required=True, help="comma-separated file stems to use")
    p.add_argument("--out", required=True, help="output folder (one sub-folder per sequence)")
    p.add_argument("--sequences-per-image", type=int, default=2)
    p.add_argument("--angles", default="15,25,35,45,55",
                   help="out-of-plane camera angles of views 2..6, degrees")
    p.add_argument("--width", type=int, default=800)
    p.add_argument("--height", type=int, default=600)
    p.add_argument("--focal", type=float, default=0.9,
                   help="focal length as a fraction of the view width")
    p.add_argument("--max-zoom-change", type=float, default=1.4,
                   help="views zoom by a log-uniform factor in [1/Z, Z]")
    p.add_argument("--max-rotation", type=float, default=20.0, help="in-plane rotation, +-deg")
    p.add_argument("--seed", type=int, default=1)
    return p.parse_args(argv)


def rotation(axis, angle):
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    r, _ = cv2.Rodrigues(axis * angle)
    return r


def orbit_homography(k_mat, angle, axis_angle, zoom, roll):
    """View-k pixels from reference pixels for a camera orbiting the plane point on the axis.

    The plane is z = 1 in the reference camera; the camera rotates by `angle` about an in-plane
    axis through the pivot (0, 0, 1): X' = R (X - P) + P, so on the plane (n = (0, 0, 1))
    X' = (R + (I - R) P n^T) X. Zoom and roll act in the new image about its centre.
    """
    axis = np.array([math.cos(axis_angle), math.sin(axis_angle), 0.0])
    r = rotation(axis, angle)
    pivot = np.array([[0.0], [0.0], [1.0]])
    n = np.array([[0.0, 0.0, 1.0]])
    h_norm = r + (np.eye(3) - r) @ pivot @ n
    h = k_mat @ h_norm @ np.linalg.inv(k_mat)
    c, s = math.cos(roll), math.sin(roll)
    cx, cy = k_mat[0, 2], k_mat[1, 2]
    t1 = np.array([[1, 0, -cx], [0, 1, -cy], [0, 0, 1]], np.float64)
    a = np.array([[zoom * c, -zoom * s, 0], [zoom * s, zoom * c, 0], [0, 0, 1]], np.float64)
    t2 = np.array([[1, 0, cx], [0, 1, cy], [0, 0, 1]], np.float64)
    return t2 @ a @ t1 @ h


def photometric(img, rng):
    x = img.astype(np.float32) / 255.0
    x = np.power(np.clip(x, 0, 1), rng.uniform(0.8, 1.25))
    x = (x - 0.5) * rng.uniform(0.8, 1.2) + 0.5 + rng.uniform(-0.08, 0.08)
    h, w = x.shape
    d = rng.uniform(0, 2 * math.pi)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    ramp = ((xx - w / 2) * math.cos(d) + (yy - h / 2) * math.sin(d)) / (0.5 * max(w, h))
    x = x * (1 + rng.uniform(0, 0.2) * ramp)
    x = x * 255 + rng.normal(0, rng.uniform(0, 3), size=x.shape)
    return np.clip(np.round(x), 0, 255).astype(np.uint8)


def to_ppm(gray):
    """PPM needs three channels (HPatches ships colour PPMs; the benchmark reads them grey)."""
    return cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)


def render(src, view_from_src_inv, size, scale_hint):
    """Renders a view (size) whose pixels map to source pixels by view_from_src_inv."""
    sigma = 0.5 * math.sqrt(max(scale_hint ** 2 - 1, 0.0))
    blurred = cv2.GaussianBlur(src, (0, 0), sigma) if sigma > 0.3 else src
    return cv2.warpPerspective(blurred, view_from_src_inv, size,
                               flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def local_scale(m, x, y):
    """Source pixels per view pixel of the dst->src map m at (x, y) (sqrt of |det J|)."""
    p = m @ np.array([x, y, 1.0])
    w = p[2]
    j = (m[:2, :2] * w - np.outer(p[:2], m[2, :2])) / (w * w)
    return math.sqrt(abs(np.linalg.det(j)))


def make_sequence(src, out_dir, args, rng, angles):
    h_src, w_src = src.shape
    w, h = args.width, args.height
    # Reference: a centred crop shown at `base` source pixels per view pixel (whole crop fits).
    base = min(w_src / w, h_src / h) * rng.uniform(0.6, 0.9)
    cx_src = w_src / 2 + rng.uniform(-0.1, 0.1) * w_src
    cy_src = h_src / 2 + rng.uniform(-0.1, 0.1) * h_src
    src_from_ref = np.array([[base, 0, cx_src - base * w / 2], [0, base, cy_src - base * h / 2],
                             [0, 0, 1]], np.float64)
    k_mat = np.array([[args.focal * w, 0, w / 2], [0, args.focal * w, h / 2], [0, 0, 1]])
    os.makedirs(out_dir, exist_ok=True)
    ref = render(src, src_from_ref, (w, h), base)
    cv2.imwrite(os.path.join(out_dir, "1.ppm"), to_ppm(photometric(ref, rng)))
    axis_angle = rng.uniform(0, 2 * math.pi)
    for k, angle in enumerate(angles, start=2):
        zoom = math.exp(rng.uniform(-1, 1) * math.log(args.max_zoom_change))
        roll = math.radians(rng.uniform(-args.max_rotation, args.max_rotation))
        sign = 1 if rng.random() < 0.5 else -1
        view_from_ref = orbit_homography(k_mat, sign * math.radians(angle),
                                         axis_angle + rng.uniform(-0.3, 0.3), zoom, roll)
        src_from_view = src_from_ref @ np.linalg.inv(view_from_ref)
        img = render(src, src_from_view, (w, h), local_scale(src_from_view, w / 2, h / 2))
        cv2.imwrite(os.path.join(out_dir, f"{k}.ppm"), to_ppm(photometric(img, rng)))
        np.savetxt(os.path.join(out_dir, f"H_1_{k}"), view_from_ref / view_from_ref[2, 2],
                   fmt="%.10e")


def main(argv=None):
    args = parse_args(argv)
    rng = np.random.default_rng(args.seed)
    angles = [float(a) for a in args.angles.split(",")]
    if len(angles) != 5:
        raise SystemExit("--angles: five angles (views 2..6)")
    for name in args.names.split(","):
        path = os.path.join(args.images, name + ".png")
        src = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if src is None:
            raise SystemExit(f"{path}: cannot read the image")
        for s in range(args.sequences_per_image):
            out_dir = os.path.join(args.out, f"{name}_{s}")
            make_sequence(src, out_dir, args, rng, angles)
            print(f"wrote {out_dir}", flush=True)


if __name__ == "__main__":
    main()
