#!/usr/bin/env python3
"""REPORT.md's plots and its cost model, from the CSV files `sph2d bench --csv` wrote.

    python3 docs/plots.py            # reads docs/bench/*.csv, writes docs/*.svg, prints the model

No packages beyond Python's own: the SVG is written as text. Which CSV feeds which figure is
listed in FIGURES at the bottom; the model's equations are REPORT.md's section 6.
"""
import csv
import math
import os
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.join(HERE, "bench")

COLOURS = ["#000000", "#0072b2", "#d55e00", "#e69f00", "#009e73", "#56b4e9", "#cc79a7",
           "#005a3c", "#8c3200", "#5a3ca0", "#999999"]


def rows(name):
    """The rows of a CSV in docs/bench/, past its `#` comment lines."""
    with open(os.path.join(BENCH, name)) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def num(r, key):
    return float(r[key])


def busy(r):
    """The workers' busy µs a step, one per worker (the CSV joins them with ';')."""
    return [float(x) for x in r["worker_busy_us"].split(";")]


class Svg:
    def __init__(self, width, height):
        self.w, self.h, self.parts = width, height, []

    def add(self, s):
        self.parts.append(s)

    def text(self, x, y, s, size=13, anchor="start", rotate=None, weight="normal"):
        t = f' transform="rotate({rotate} {x:.1f} {y:.1f})"' if rotate else ""
        s = s.replace("&", "&amp;").replace("<", "&lt;")
        self.add(f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size}" text-anchor="{anchor}" '
                 f'font-weight="{weight}" font-family="sans-serif"{t}>{s}</text>')

    def line(self, pts, colour, width=2, dash=None):
        d = f' stroke-dasharray="{dash}"' if dash else ""
        p = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
        self.add(f'<polyline points="{p}" fill="none" stroke="{colour}" stroke-width="{width}"{d}/>')

    def rect(self, x, y, w, h, colour):
        self.add(f'<rect x="{x:.1f}" y="{y:.1f}" width="{w:.1f}" height="{h:.1f}" fill="{colour}"/>')

    def dot(self, x, y, colour, r=3.5, hollow=False):
        fill = "white" if hollow else colour
        self.add(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{r}" fill="{fill}" stroke="{colour}" '
                 f'stroke-width="1.5"/>')

    def save(self, path):
        with open(path, "w") as f:
            f.write(f'<svg xmlns="http://www.w3.org/2000/svg" width="{self.w}" height="{self.h}" '
                    f'viewBox="0 0 {self.w} {self.h}">\n<rect width="100%" height="100%" '
                    f'fill="white"/>\n' + "\n".join(self.parts) + "\n</svg>\n")


class Axes:
    """A plot area with linear or log axes; `ticks` are the values labelled on each."""

    def __init__(self, svg, box, xr, yr, xlog=False, ylog=False, legend_below=0):
        self.svg, (self.x0, self.y0, self.x1, self.y1) = svg, box
        self.xr, self.yr, self.xlog, self.ylog = xr, yr, xlog, ylog
        # With legend_below = n, the legend's n lines sit at the plot's bottom left.
        self.legend_top = self.y0 if not legend_below else self.y1 - 16 * legend_below - 8

    def _f(self, v, r, log):
        if log:
            return (math.log10(v) - math.log10(r[0])) / (math.log10(r[1]) - math.log10(r[0]))
        return (v - r[0]) / (r[1] - r[0])

    def xy(self, x, y):
        return (self.x0 + self._f(x, self.xr, self.xlog) * (self.x1 - self.x0),
                self.y1 - self._f(y, self.yr, self.ylog) * (self.y1 - self.y0))

    def frame(self, title, xlabel, ylabel, xticks, yticks, fmt=lambda v: f"{v:g}"):
        s = self.svg
        s.add(f'<rect x="{self.x0}" y="{self.y0}" width="{self.x1 - self.x0}" '
              f'height="{self.y1 - self.y0}" fill="none" stroke="black"/>')
        for v in xticks:
            x, _ = self.xy(v, self.yr[0])
            s.line([(x, self.y1), (x, self.y1 + 5)], "black", 1)
            s.text(x, self.y1 + 18, fmt(v), 11, "middle")
        for v in yticks:
            _, y = self.xy(self.xr[0], v)
            s.line([(self.x0, y), (self.x1, y)], "#dddddd", 1)
            s.text(self.x0 - 6, y + 4, fmt(v), 11, "end")
        s.text((self.x0 + self.x1) / 2, self.y0 - 10, title, 14, "middle", weight="bold")
        s.text((self.x0 + self.x1) / 2, self.y1 + 36, xlabel, 12, "middle")
        s.text(self.x0 - 48, (self.y0 + self.y1) / 2, ylabel, 12, "middle", rotate=-90)

    def series(self, pts, colour, label, k, dash=None, hollow=False, dots=True):
        pts = sorted(pts)
        if not pts:
            return
        self.svg.line([self.xy(*p) for p in pts], colour, 2, dash)
        for p in pts if dots else []:
            self.svg.dot(*self.xy(*p), colour, hollow=hollow)
        lx, ly = self.x0 + 10, self.legend_top + 16 + 16 * k
        self.svg.line([(lx, ly - 4), (lx + 22, ly - 4)], colour, 2, dash)
        self.svg.text(lx + 28, ly, label, 11)


def label(r):
    return r["backend"] + (" (copy)" if r["snapshot"] == "copy" else "")


def throughput(sweep, out):
    """Steps/s against particles, every backend at 2 workers (seq at 1)."""
    svg = Svg(760, 500)
    ps = sorted({int(r["particles"]) for r in sweep})
    ys = [num(r, "steps_per_s_median") for r in sweep]
    keys = []
    for r in sweep:
        if (r["backend"], r["snapshot"]) not in keys:
            keys.append((r["backend"], r["snapshot"]))
    ax = Axes(svg, (80, 40, 740, 440), (ps[0] * 0.7, ps[-1] * 1.4),
              (min(ys) * 0.7, max(ys) * 1.5), True, True, legend_below=len(keys))
    ax.frame("Dam break: steps/s against particles (2 workers)", "fluid particles",
             "steps/s (median)", ps, [1, 10, 100, 1000, 10000],
             lambda v: f"{v:,.0f}")
    for k, key in enumerate(keys):
        pts = [(int(r["particles"]), num(r, "steps_per_s_median")) for r in sweep
               if (r["backend"], r["snapshot"]) == key
               and (r["backend"] == "seq" or r["workers"] == "2")]
        ax.series(pts, COLOURS[k % len(COLOURS)], key[0] + (" (copy)" if key[1] == "copy" else ""),
                  k, dash="5,3" if key[1] == "copy" else None)
    svg.save(out)


def phases(sweep, out, particles):
    """Where a step goes, stacked, per backend at one size (2 workers; seq at 1)."""
    picked = [r for r in sweep if int(r["particles"]) == particles
              and (r["backend"] == "seq" or r["workers"] == "2")]
    parts = [("coordinator (the sort)", "#999999"), ("density: computing", "#0072b2"),
             ("density: waiting, messages", "#56b4e9"), ("forces: computing", "#d55e00"),
             ("forces: waiting, messages", "#e69f00"), ("domains: one pass, computing", "#009e73"),
             ("domains: waiting, halos", "#8fd9b6")]

    def split(r):
        if r["backend"].endswith("domains") or r["backend"] == "mpi":
            # The domains report their whole step: the busiest domain's computing, the rest.
            step, compute = num(r, "domain_step_us"), num(r, "domain_step_compute_us")
            return [num(r, "coordinator_us"), 0, 0, 0, 0, compute, step - compute]
        dens, dc = num(r, "density_us"), num(r, "density_compute_us")
        forc, fc = num(r, "forces_us"), num(r, "forces_compute_us")
        return [num(r, "sort_us"), dc, dens - dc, fc, forc - fc, 0, 0]

    total = max(sum(split(r)) for r in picked)
    svg = Svg(760, 120 + 34 * len(picked))
    x0, x1, y = 190, 680, 60
    svg.text(400, 24, f"Where a step goes, {particles:,} particles, 2 workers (µs a step)", 14,
             "middle", weight="bold")
    for r in picked:
        svg.text(x0 - 8, y + 17, label(r) + ("" if r["backend"] == "seq" else " 2"), 12, "end")
        x = x0
        for (name, colour), v in zip(parts, split(r)):
            w = v / total * (x1 - x0)
            svg.rect(x, y, w, 24, colour)
            x += w
        svg.text(x + 4, y + 17, f"{sum(split(r)):,.0f}", 11)
        y += 34
    lx = x0
    for k, (name, colour) in enumerate(parts):
        cx, cy = lx + (k % 3) * 190, y + 14 + (k // 3) * 18
        svg.rect(cx, cy - 10, 12, 12, colour)
        svg.text(cx + 16, cy, name, 11)
    svg.h = y + 70
    svg.save(out)


def copy_against_arc(sweep, out):
    """The actor backends with one shared snapshot against a copy per worker and phase."""
    svg = Svg(760, 460)
    ps = sorted({int(r["particles"]) for r in sweep if r["snapshot"] == "copy"})
    pairs = []
    for b in ["actix", "actix-sync", "channels"]:
        for p in ps:
            get = lambda s: [r for r in sweep if r["backend"] == b and r["snapshot"] == s
                             and r["workers"] == "2" and int(r["particles"]) == p]
            a, c = get("arc"), get("copy")
            if a and c:
                pairs.append((b, p, num(c[0], "steps_per_s_median") / num(a[0], "steps_per_s_median")))
    ax = Axes(svg, (80, 40, 740, 400), (ps[0] * 0.7, ps[-1] * 1.4), (0.0, 1.3), True, False)
    ax.frame("Copying the snapshot for every worker and phase (Pony's way), 2 workers",
             "fluid particles", "steps/s with copy ÷ with Arc", ps, [0, 0.25, 0.5, 0.75, 1.0, 1.25],
             lambda v: f"{v:,.0f}" if v >= 100 else f"{v:g}")
    for k, b in enumerate(["actix", "actix-sync", "channels"]):
        ax.series([(p, v) for bb, p, v in pairs if bb == b], COLOURS[k + 1], b, k)
    svg.save(out)


def granularity(domains, out):
    """Steps/s against the number of domains on two threads."""
    svg = Svg(760, 460)
    ds = sorted({int(r["domains"]) for r in domains})
    ys = [num(r, "steps_per_s_median") for r in domains]
    ax = Axes(svg, (80, 40, 740, 400), (ds[0] * 0.8, ds[-1] * 1.25),
              (min(ys) * 0.6, max(ys) * 1.6), True, True)
    ax.frame("Granularity: domains on 2 threads", "domains", "steps/s (median)", ds,
             [10, 30, 100, 300, 1000, 3000], lambda v: f"{v:,.0f}")
    keys = sorted({(r["backend"], int(r["particles"])) for r in domains}, key=lambda k: (k[1], k[0]))
    for k, key in enumerate(keys):
        pts = [(int(r["domains"]), num(r, "steps_per_s_median")) for r in domains
               if (r["backend"], int(r["particles"])) == key]
        ax.series(pts, COLOURS[(k + 1) % len(COLOURS)], f"{key[0]}, {key[1]:,} particles", k,
                  dash="5,3" if key[0] == "actix-domains" else None)
    svg.save(out)


# The cost model (REPORT section 6). Times in µs a step.
WATER_COLUMNS = {100352: 250, 999698: 790}  # columns of cells the water spans, on average


def model(sweep, particles):
    at = lambda b, w: next(r for r in sweep if r["backend"] == b and r["workers"] == str(w)
                           and int(r["particles"]) == particles and r["snapshot"] == "arc")
    seq = at("seq", 1)
    t_seq = 1e6 / num(seq, "steps_per_s_median")
    compute = num(seq, "density_compute_us") + num(seq, "forces_compute_us")
    out = {"seq_us": t_seq}
    # rayon: T = S + kC/K + O
    r2 = at("rayon", 2)
    S = num(r2, "sort_us")
    k = 2 * (num(r2, "density_compute_us") + num(r2, "forces_compute_us")) / compute
    O = 1e6 / num(r2, "steps_per_s_median") - S - k * compute / 2
    out["rayon"] = dict(S=S, C=compute, k=k, O=O,
                        T=lambda K: S + (compute if K == 1 else k * compute) / K + O)
    # actix: T = S + kC/K + g + K m, m fitted to the two-worker step
    a2 = at("actix", 2)
    Sa = num(a2, "sort_us")
    ka = 2 * (num(a2, "density_compute_us") + num(a2, "forces_compute_us")) / compute
    g = num(a2, "density_gather_us") + num(a2, "forces_gather_us")
    m = (1e6 / num(a2, "steps_per_s_median") - Sa - ka * compute / 2 - g) / 2
    out["actix"] = dict(S=Sa, k=ka, g=g, m=m,
                        T=lambda K: Sa + (compute if K == 1 else ka * compute) / K + g + K * m)
    # domains: T = b kB/K (1 + 2K/W) + o + K · 10 µs
    d1, d2 = at("channels-domains", 1), at("channels-domains", 2)
    B = 1e6 / num(d1, "steps_per_s_median")
    W = WATER_COLUMNS[particles]
    two = busy(d2)
    b = max(two) / statistics.mean(two)
    kd = 2 * statistics.mean(two) / (B * (1 + 4 / W))
    c = num(d2, "coordinator_us") / 2  # the coordinator's own work, per domain
    o = 1e6 / num(d2, "steps_per_s_median") - max(two) - 2 * c
    out["domains"] = dict(B=B, b=b, k=kd, o=o, c=c, W=W,
                          T=lambda K: (B if K == 1 else b * kd * B / K * (1 + 2 * K / W) + o
                                       + K * c))
    measured = {}
    for name, backend in [("rayon", "rayon"), ("actix", "actix"), ("domains", "channels-domains")]:
        for w in (1, 2):
            measured[(name, w)] = num(at(backend, w), "steps_per_s_median") / num(seq, "steps_per_s_median")
    out["measured"] = measured
    return out


def scaling(sweep, out):
    """Speed-up over seq against workers: the model's lines, the measured points."""
    svg = Svg(760, 460)
    ks = [1, 2, 4, 8, 16, 32, 64]
    ax = Axes(svg, (80, 40, 740, 400), (0.8, 80), (0.2, 64), True, True)
    ax.frame("Speed-up over seq: the cost model (lines), measured (dots)", "workers (cores)",
             "speed-up", ks, [0.25, 0.5, 1, 2, 4, 8, 16, 32, 64])
    ax.series([(1, 1), (64, 64)], "#cccccc", "ideal", 0, dash="2,3", dots=False)
    k = 1
    for particles in sorted(WATER_COLUMNS):
        m = model(sweep, particles)
        for name, colour in [("rayon", COLOURS[1]), ("actix", COLOURS[2]), ("domains", COLOURS[7])]:
            dash = None if particles == 100352 else "6,3"
            ax.series([(K, m["seq_us"] / m[name]["T"](K)) for K in ks], colour,
                      f"{name}, {particles:,} particles", k, dash=dash, dots=False)
            for w in (1, 2):
                svg.dot(*ax.xy(w, m["measured"][(name, w)]), colour, r=5, hollow=True)
            k += 1
    svg.save(out)


# DFSPH on the domains: five passes a step and two an iteration, each iteration one round of
# halo refresh and reduction (o + Kc, as a WCSPH step's), I iterations a step (both solves).
DFSPH_PASSES, DFSPH_ITERATIONS = 5, (6.2,)  # the dam break at 10,082: 5.20 + 1.00 (docs/bench/dfsph-step-control.txt)


def dfsph_domains(m, K, iterations):
    d = m["domains"]
    one_pass = m["rayon"]["C"] / 2  # WCSPH's two passes' computing, halved
    work = (DFSPH_PASSES + 2 * iterations) * one_pass
    if K == 1:
        return work, 0.0
    compute = d["b"] * d["k"] * work / K * (1 + 2 * K / d["W"])
    return compute, (iterations + 1) * (d["o"] + K * d["c"])


# One rank per machine: t_net = 5 alpha + 2 S / beta (five messages in sequence: the dt, two halo
# refreshes, the migrants, the report), 1/beta = 1/beta_link + 1/beta_serial, with beta_serial from
# docs/bench/pingpong.txt (a 64 KiB round trip in 108 us), alpha and beta_link typical published
# figures, S what a domain sends a step in the sweep (the larger of the two).
SERIAL_BYTES_PER_S = 1.2e9
NETWORKS = [("10 GbE", 25.0, 1.25e9), ("InfiniBand HDR", 2.0, 12.5e9)]


def halo_bytes(sweep, particles):
    """The larger of what the two channels-domains send a step (halos and migrants)."""
    row = next(r for r in sweep if r["backend"] == "channels-domains" and r["workers"] == "2"
               and int(r["particles"]) == particles)
    return max(float(b) for b in row["worker_bytes_per_step"].split(";"))


def print_network(sweep):
    for particles in sorted(WATER_COLUMNS):
        m = model(sweep, particles)
        halo = halo_bytes(sweep, particles)
        for name, alpha_us, link in NETWORKS:
            beta = 1 / (1 / link + 1 / SERIAL_BYTES_PER_S)
            t_net = 5 * alpha_us + 2 * halo / beta * 1e6
            cells = ", ".join(f"{K}: {m['seq_us'] / (m['domains']['T'](K) + t_net):.2f}"
                              for K in (4, 16, 64))
            print(f"{particles} particles over {name} (S = {halo / 1024:.0f} KiB): t_net {t_net / 1000:.2f} ms;"
                  f" speed-up {cells}")


def print_model(sweep):
    for particles in sorted(WATER_COLUMNS):
        m = model(sweep, particles)
        for iterations in DFSPH_ITERATIONS:
            seq = sum(dfsph_domains(m, 1, iterations))
            cells = []
            for K in (2, 4, 16, 64):
                compute, sync = dfsph_domains(m, K, iterations)
                cells.append(f"{K}: {seq / (compute + sync):.2f} (sync {sync / (compute + sync):.0%})")
            print(f"{particles} particles, DFSPH on the domains, I = {iterations}: " + ", ".join(cells))
        print(f"{particles} particles: seq {m['seq_us'] / 1000:.2f} ms a step")
        for name in ("rayon", "actix", "domains"):
            parts = ", ".join(f"{k} = {v / 1000:.4f} ms" if k in "SCOBgmoc" and len(k) == 1 else
                              f"{k} = {v:.3f}" for k, v in m[name].items() if k != "T")
            pred = " ".join(f"{K}: {m['seq_us'] / m[name]['T'](K):.2f}" for K in (1, 2, 4, 16, 64))
            meas = " ".join(f"{w}: {m['measured'][(name, w)]:.2f}" for w in (1, 2))
            print(f"  {name}: {parts}\n    predicted speed-up {pred}; measured {meas}")


def answer(runs, out):
    """Wall time to the dam break's t = 0.3 s per program (bars: the median round; dots: each
    round), with its steps and iterations a step."""
    svg = Svg(820, 80 + 46 * len(runs))
    x0, x1, y = 160, 500, 56
    longest = max(max(float(t) for t in r["wall_s_rounds"].split(";")) for r in runs)
    svg.text(380, 24, "Time to t = 0.3 s of the dam break, 10,082 particles, one core", 14,
             "middle", weight="bold")
    for r in runs:
        rounds = [float(t) for t in r["wall_s_rounds"].split(";")]
        colour = COLOURS[2] if r["program"].startswith("salva") else COLOURS[1]
        if "WCSPH" in r["program"]:
            colour = COLOURS[0]
        svg.text(x0 - 8, y + 17, r["program"], 12, "end")
        svg.rect(x0, y, statistics.median(rounds) / longest * (x1 - x0), 24, colour)
        for t in rounds:
            svg.dot(x0 + t / longest * (x1 - x0), y + 12, "#333333", r=2.5, hollow=True)
        its = (f", {float(r['density_iterations']):.1f} + {float(r['divergence_iterations']):.1f}"
               " iterations" if r["density_iterations"] else "")
        svg.text(x1 + 8, y + 17, f"{statistics.median(rounds):.1f} s; {int(r['steps']):,} steps{its}",
                 11)
        y += 46
    svg.save(out)


FIGURES = [
    ("sweep.csv", throughput, "throughput.svg"),
    ("sweep.csv", lambda r, o: phases(r, o, 100352), "phases.svg"),
    ("sweep.csv", copy_against_arc, "copy.svg"),
    ("domains.csv", granularity, "granularity.svg"),
    ("sweep.csv", scaling, "scaling.svg"),
    ("answer.csv", answer, "answer.svg"),
]

if __name__ == "__main__":
    for source, draw, target in FIGURES:
        draw(rows(source), os.path.join(HERE, target))
        print(f"docs/{target} from docs/bench/{source}", file=sys.stderr)
    print_model(rows("sweep.csv"))
    print_network(rows("sweep.csv"))
