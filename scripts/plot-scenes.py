#!/usr/bin/env python3
"""The README's scene curve: frame time against instance count, from scripts/bench-scenes.sh.

    python3 scripts/plot-scenes.py build/out/bench-scenes/bench-scenes.json docs/images/scenes.svg

Left: median frame time (ms, log scale) of vkadf and Embree, primary rays and primary + shadow +
AO, against the number of instances (log scale). Right: what vkadf's frame time follows, per ray:
the share of rays that hit, the instances each ray enters and the sphere-tracing steps, against
the same counts. Writes a self-contained SVG (no plotting library needed); the same JSON gives
the same bytes.
"""
import json
import math
import os
import sys

WIDTH, HEIGHT = 900, 360
PANEL_W, PANEL_H = 340, 250
LEFT = (70, 40)
RIGHT = (520, 40)
COLOURS = {"vkadf": "#1f77b4", "embree": "#d62728"}


def embree_ms(scene, workload):
    """The peer's median wall time of the BVH with less CPU time, as bench-scenes.sh's table."""
    runs = [r for r in (scene["embree"]["instanced"], scene["embree"].get("flat")) if r]
    best = min(runs, key=lambda r: r[workload]["cpu_ms_per_frame"])
    return best[workload]["median_ms"]


def vkadf_mode(scene, effects):
    if not scene.get("vkadf"):
        return None
    for mode in scene["vkadf"]["modes"]:
        if ("+shadows" in mode["mode"]) == effects:
            return mode
    return None


def series(scenes):
    out = {
        "vkadf primary": [], "vkadf + shadows + AO": [], "Embree primary": [], "Embree + shadow + 8 AO": [],
        "hit share": [], "instances entered": [], "steps": [],
    }
    for s in scenes:
        n = s["instances"]
        out["Embree primary"].append((n, embree_ms(s, "primary")))
        out["Embree + shadow + 8 AO"].append((n, embree_ms(s, "shaded")))
        plain, effects = vkadf_mode(s, False), vkadf_mode(s, True)
        if plain:
            out["vkadf primary"].append((n, plain["median_ms"]))
            out["hit share"].append((n, plain["hit_fraction"]))
            out["instances entered"].append((n, plain["mean_instances_entered"]))
            out["steps"].append((n, plain["mean_steps"]))
        if effects:
            out["vkadf + shadows + AO"].append((n, effects["median_ms"]))
    return out


def log_range(values):
    lo = math.floor(math.log10(min(values)))
    hi = math.ceil(math.log10(max(values)))
    return lo, max(hi, lo + 1)


def panel(svg, origin, title, x_decades, y_decades, y_label, lines):
    ox, oy = origin
    x0, x1 = x_decades
    y0, y1 = y_decades

    def at(x, y):
        px = ox + (math.log10(x) - x0) / (x1 - x0) * PANEL_W
        py = oy + PANEL_H - (math.log10(y) - y0) / (y1 - y0) * PANEL_H
        return px, py

    svg.append(f'<rect x="{ox}" y="{oy}" width="{PANEL_W}" height="{PANEL_H}" fill="none" stroke="#888"/>')
    svg.append(f'<text x="{ox + PANEL_W / 2}" y="{oy - 12}" text-anchor="middle" font-weight="bold">{title}</text>')
    for d in range(x0, x1 + 1):
        px, _ = at(10.0**d, 10.0**y0)
        svg.append(f'<line x1="{px:.1f}" y1="{oy}" x2="{px:.1f}" y2="{oy + PANEL_H}" stroke="#eee"/>')
        svg.append(f'<text x="{px:.1f}" y="{oy + PANEL_H + 16}" text-anchor="middle">{10**d:,}</text>')
    for d in range(y0, y1 + 1):
        _, py = at(10.0**x0, 10.0**d)
        label = f"{10.0**d:g}"
        svg.append(f'<line x1="{ox}" y1="{py:.1f}" x2="{ox + PANEL_W}" y2="{py:.1f}" stroke="#eee"/>')
        svg.append(f'<text x="{ox - 6}" y="{py + 4:.1f}" text-anchor="end">{label}</text>')
    svg.append(f'<text x="{ox + PANEL_W / 2}" y="{oy + PANEL_H + 34}" text-anchor="middle">instances</text>')
    svg.append(f'<text transform="translate({ox - 48},{oy + PANEL_H / 2}) rotate(-90)" text-anchor="middle">{y_label}</text>')
    for k, (name, points, colour, dashed) in enumerate(lines):
        if not points:
            continue
        path = " ".join(f"{'M' if i == 0 else 'L'}{at(x, y)[0]:.1f},{at(x, y)[1]:.1f}" for i, (x, y) in enumerate(points))
        dash = ' stroke-dasharray="6,4"' if dashed else ""
        svg.append(f'<path d="{path}" fill="none" stroke="{colour}" stroke-width="2"{dash}/>')
        for x, y in points:
            px, py = at(x, y)
            svg.append(f'<circle cx="{px:.1f}" cy="{py:.1f}" r="3" fill="{colour}"/>')
        ly = oy + 14 + 16 * k
        svg.append(f'<line x1="{ox + 10}" y1="{ly - 4}" x2="{ox + 34}" y2="{ly - 4}" stroke="{colour}" stroke-width="2"{dash}/>')
        svg.append(f'<text x="{ox + 40}" y="{ly}">{name}</text>')


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plot-scenes.py BENCH-SCENES.json OUT.svg")
    with open(sys.argv[1]) as f:
        bench = json.load(f)
    data = series(bench["scenes"])
    counts = [s["instances"] for s in bench["scenes"]]
    x_decades = log_range(counts)
    times = [y for key in ("vkadf primary", "vkadf + shadows + AO", "Embree primary", "Embree + shadow + 8 AO")
             for _, y in data[key]]
    work = [y for key in ("hit share", "instances entered", "steps") for _, y in data[key] if y > 0]
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" font-family="sans-serif" '
           f'font-size="12"><rect width="100%" height="100%" fill="white"/>']
    panel(svg, LEFT, f"frame time, {bench['size']}", x_decades, log_range(times), "ms", [
        ("vkadf primary", data["vkadf primary"], COLOURS["vkadf"], False),
        ("vkadf + shadows + AO", data["vkadf + shadows + AO"], COLOURS["vkadf"], True),
        ("Embree primary", data["Embree primary"], COLOURS["embree"], False),
        ("Embree + shadow + 8 AO", data["Embree + shadow + 8 AO"], COLOURS["embree"], True),
    ])
    panel(svg, RIGHT, "vkadf's work per ray", x_decades, log_range(work) if work else (-1, 1), "per ray", [
        ("share of rays that hit", [(x, y) for x, y in data["hit share"] if y > 0], "#2ca02c", False),
        ("instances entered", [(x, y) for x, y in data["instances entered"] if y > 0], "#9467bd", False),
        ("sphere-tracing steps", [(x, y) for x, y in data["steps"] if y > 0], "#ff7f0e", False),
    ])
    svg.append("</svg>")
    tmp = sys.argv[2] + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(svg) + "\n")
    os.replace(tmp, sys.argv[2])


if __name__ == "__main__":
    main()
