"""The lobovsky preset's front against TrixiParticles.jl's converged H/400 free-slip front.

usage: python3 docs/bench/front_vs_reference.py OUT_DIR... (each a `sph2d run --scenario lobovsky`
folder). Prints (x_max - 2H)/H at t sqrt(g/H) = 1, 1.5, 2 (linear between rows) and the mean
|difference| from the reference over t sqrt(g/H) in [0.5, 2.3], on the run's own rows.
"""
import csv, json, math, sys
from pathlib import Path

REFERENCE = Path(__file__).resolve().parents[3] / "shared/peers/trixi-lobovsky/trixi_lobovsky_wcsph_400.csv"


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def at(ts, xs, t):
    for (t0, x0), (t1, x1) in zip(zip(ts, xs), zip(ts[1:], xs[1:])):
        if t0 <= t <= t1:
            return x0 + (x1 - x0) * (t - t0) / (t1 - t0) if t1 > t0 else x0
    return float("nan")


def main(dirs, reference=REFERENCE):
    ref = rows(reference)
    rt = [float(r["t_star"]) for r in ref]
    rx = [float(r["front_x_over_H"]) - 2.0 for r in ref]
    print("run                               Z(1)   Z(1.5)  Z(2)   mean|diff| 0.5-2.3")
    print("reference (Trixi WCSPH H/400)    %5.3f  %5.3f  %5.3f" % tuple(at(rt, rx, t) for t in (1, 1.5, 2)))
    for d in dirs:
        info = json.load(open(Path(d) / "run.json"))
        h = info["column_width_m"]  # the preset's length scale: the water's height H
        g = info["gravity_m_s2"]
        series = rows(Path(d) / "series.csv")
        ts = [float(r["time_s"]) * math.sqrt(g / h) for r in series]
        xs = [float(r["front_x_m"]) / h - 2.0 for r in series]
        diffs = [abs(x - at(rt, rx, t)) for t, x in zip(ts, xs) if 0.5 <= t <= 2.3]
        z = tuple(at(ts, xs, t) for t in (1, 1.5, 2))
        print("%-32s %5.3f  %5.3f  %5.3f  %5.3f" % ((Path(d).name,) + z + (sum(diffs) / len(diffs),)))


if __name__ == "__main__":
    main(sys.argv[1:])
