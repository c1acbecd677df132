"""Times scipy's ConvexHull (Qhull) in-process on the GWS benchmark's wrenches, the
side-by-side reference for `palpate bench` (book/src/benchmarks.md).

    palpate bench --gws-only --write-gws-grasps DIR
    .venv/bin/python scripts/bench-gws-scipy.py DIR

DIR/wrenches.json holds the primitive wrenches of the single 12-contact cylinder grasp
followed by those of the 1000-grasp batch, exactly as palpate builds them. Prints the
median time of one hull of the single grasp (50 runs) and the mean time per grasp over
the batch, with the volume and the epsilon read from Qhull's facet offsets.
"""
import json
import statistics
import sys
import time

import numpy as np
from scipy.spatial import ConvexHull


def hull(w):
    h = ConvexHull(w)
    return h.volume, float((-h.equations[:, -1]).min())


def main():
    folder = sys.argv[1]
    with open(f"{folder}/wrenches.json") as f:
        sets = [np.array(w, dtype=float) for w in json.load(f)]
    single, batch = sets[0], sets[1:]
    times = []
    for _ in range(50):
        t0 = time.perf_counter()
        volume, epsilon = hull(single)
        times.append((time.perf_counter() - t0) * 1e3)
    print(
        f"scipy ConvexHull of the {len(single) // 8}-contact grasp ({len(single)} wrenches, 50 runs): "
        f"mean {statistics.mean(times):.2f} ms, median {statistics.median(times):.2f} ms "
        f"(volume {volume:.4e}, epsilon {epsilon:.4f})"
    )
    t0 = time.perf_counter()
    for w in batch:
        hull(w)
    per = (time.perf_counter() - t0) * 1e3 / len(batch)
    print(f"scipy ConvexHull over the batch of {len(batch)} grasps: {per:.2f} ms per grasp")


if __name__ == "__main__":
    main()
