"""Step 1: fit one superquadric (paper, section V.A) to a noisy, partial point cloud, and record it.

A superquadric has 13 parameters: three scales a1, a2, a3 [m], two exponents e1, e2 (how square or round it
is along its z axis and in its cross-section), two tapers, and a pose. This script samples a known SQ, keeps
only the half a camera would see, adds noise, fits an SQ to what is left, and compares the two.

    python examples/01_fit_superquadric.py          # writes logs/examples/01_fit.rrd and 01_fit.png
    toolmacgyver view logs/examples/01_fit.rrd
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from toolmacgyver.superquadric import Superquadric, fit


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("logs/examples"), help="where the outputs go")
    parser.add_argument("--noise", type=float, default=0.001, help="noise standard deviation [m]")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)

    truth = Superquadric.from_params(
        [0.05, 0.03, 0.08],
        [0.4, 1.4],
        euler_zyx=[0.4, 0.2, -0.1],
        translation=[0.0, 0.0, 0.1],
        taper=[0.2, 0.0],
    )
    points = truth.sample(3000, rng=rng)
    camera = np.array([0.4, -0.3, 0.5])
    seen = points[
        (points - truth.translation) @ (camera - truth.translation) > 0
    ]  # the half facing the camera
    cloud = seen + rng.normal(0.0, args.noise, seen.shape)
    result = fit(cloud, rng=args.seed)
    sq = result.superquadric
    print(
        f"{len(cloud)} points ({args.noise * 1000:.1f} mm noise); fit {result.status} in {result.seconds * 1000:.0f} ms"
    )
    print(f"  true   scales {np.round(truth.canonical().scales * 1000, 1)} mm, exponents {truth.exponents}")
    print(
        f"  fitted scales {np.round(sq.canonical().scales * 1000, 1)} mm, exponents {np.round(sq.exponents, 3)}"
    )
    print(f"  mean distance of the points to the fitted surface: {result.residual_mean * 1000:.2f} mm")

    from toolmacgyver.viz import (
        MeshItem,
        PointsItem,
        close_recording,
        log_fit,
        log_superquadric,
        open_recording,
        render_snapshot,
    )

    args.out.mkdir(parents=True, exist_ok=True)
    stream = open_recording(args.out / "01_fit.rrd", recording_id="01_fit")
    log_fit(stream, cloud, result)
    log_superquadric(
        stream, "world/truth", truth, color=np.array([120, 120, 120, 255], np.uint8), title="truth"
    )
    close_recording(stream)

    from PIL import Image

    mesh = sq.to_mesh(32)
    fitted = [MeshItem(mesh.vertices, mesh.faces, (0.9, 0.62, 0.0, 1.0))]
    dots = [PointsItem(cloud, (0.15, 0.15, 0.15, 1.0), 0.0012)]
    # left: the cloud alone, as the camera saw it; right: the fitted SQ from the side the camera did not see
    azimuth = float(np.degrees(np.arctan2(camera[1], camera[0]))) + 180.0
    panels = [
        render_snapshot(points=dots, width=360, height=300, azimuth=azimuth),
        render_snapshot(fitted, dots, width=360, height=300, azimuth=azimuth + 150.0),
    ]
    Image.fromarray(np.hstack(panels)).save(args.out / "01_fit.png")
    print(f"recording: {args.out / '01_fit.rrd'}; picture: {args.out / '01_fit.png'}")


if __name__ == "__main__":
    main()
