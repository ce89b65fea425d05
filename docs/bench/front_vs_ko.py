"""The dam break's front against Koshizuka & Oka 1996, and between two resolutions.

usage: python3 docs/bench/front_vs_ko.py OUT_DIR... (each a `sph2d run --out` folder of the
dam break). For each run: Z - Z_exp at Koshizuka & Oka's points of data/dam_break_front.csv
within it (the series row nearest in T), their mean |dZ|, and the lead in T at the last points
(how much earlier the run reaches the experiment's Z). With two or more runs, the mean |dZ|
between each run and the first over the first run's rows (linear in T between the other's rows).
Z = front_x_m / L, T = t sqrt(2g/L), L the column's width (run.json's column_width_m).
"""
import csv, json, math, sys
from pathlib import Path

DATA = Path(__file__).resolve().parents[2] / "data/dam_break_front.csv"


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def front(d):
    info = json.load(open(Path(d) / "run.json"))
    length, g = info["column_width_m"], info["gravity_m_s2"]
    series = rows(Path(d) / "series.csv")
    ts = [float(r["time_s"]) * math.sqrt(2 * g / length) for r in series]
    zs = [float(r["front_x_m"]) / length for r in series]
    return ts, zs


def interpolate(ts, vs, t):
    for (t0, v0), (t1, v1) in zip(zip(ts, vs), zip(ts[1:], vs[1:])):
        if t0 <= t <= t1:
            return v0 + (v1 - v0) * (t - t0) / (t1 - t0) if t1 > t0 else v0
    return None


def main(dirs):
    ko = [r for r in rows(DATA) if r["source"] == "ko"]
    runs = [(Path(d).name, front(d)) for d in dirs]
    for name, (ts, zs) in runs:
        dz, leads = [], []
        for r in ko:
            t, z = float(r["T"]), float(r["Z"])
            if t > ts[-1]:
                continue
            i = min(range(len(ts)), key=lambda k: abs(ts[k] - t))
            dz.append(zs[i] - z)
            # When the run's front first reached the experiment's Z.
            reached = next((ts[k] for k in range(len(ts)) if zs[k] >= z), None)
            if reached is not None and z > 1.5:
                leads.append(t - reached)
        mean = sum(abs(x) for x in dz) / len(dz)
        lead = " ".join("%+.2f" % x for x in leads)
        print("%-24s dZ %s  mean|dZ| %.3f  lead in T at Z > 1.5: %s" % (name, " ".join("%+.3f" % x for x in dz), mean, lead))
    if len(runs) > 1:
        base_name, (bt, bz) = runs[0]
        for name, (ts, zs) in runs[1:]:
            diffs = [abs(z - v) for t, z in zip(bt, bz) if (v := interpolate(ts, zs, t)) is not None]
            print("mean |dZ| %s against %s: %.3f" % (name, base_name, sum(diffs) / len(diffs)))


if __name__ == "__main__":
    main(sys.argv[1:])
