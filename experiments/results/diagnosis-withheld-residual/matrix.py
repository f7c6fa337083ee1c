"""The withheld matrix with magnitudes no table or test uses: each effect withheld from the candidates, 3 x 3 seeds."""

import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from anytime_learning.experiments.studies.diagnosis_matrix import one

MAG = {
    "current": [(-30.0, 25.0), (18.0, -40.0), (45.0, 10.0)],
    "drag": [0.06, 0.13, 0.3],
    "actuation_delay": [2, 3, 7],
    "lateral_slip": [0.15, 0.4, 0.7],
    "sensor_bias": [-90.0, 150.0, 320.0],
}
if __name__ == "__main__":
    jobs = [({n: m}, seed, True, None) for n, ms in MAG.items() for m in ms for seed in (51, 52, 53)]  # privileged
    t = time.time()
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(one, jobs))
    json.dump({"rows": rows, "wall_s": time.time() - t}, open(sys.argv[1], "w"), default=float)
