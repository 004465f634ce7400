#!/usr/bin/env python3
"""Measurements behind the cost model of `--tracer-output auto`
(crates/beatnote-gpu/src/render/tracer_output.rs): renders two generated scenes — `steps`
(planes facing the camera, direct light only) and `box` (an open box with two blocks, 4
bounces) — over a grid of resolution, spp, bins and spectral lines, each with the tracer
writing histograms and summing phasors, alternating, warm, fastest of ROUNDS. Prints one
CSV row per case: the trace + modulate seconds (host, what the render waits for) of each
output and which output `auto` chose; then, per case, what the model's pick lost against
the faster output (its constants read from tracer_output.rs).

    tools/profile/cost_model.py [--rounds 2] [--bin target/release/beatnote] [--quick]
"""
import argparse
import itertools
import os
import re
import subprocess
import sys
import tempfile

STEPS_OBJ = "".join(
    # Five 0.3 m squares facing the camera, 0.2 m apart in depth, across the view.
    "v %g %g %g\nv %g %g %g\nv %g %g %g\nv %g %g %g\n" % (
        x0, -0.5, z, x0 + 0.3, -0.5, z, x0 + 0.3, 0.5, z, x0, 0.5, z)
    for x0, z in [(-0.75 + 0.3 * i, -4.0 - 0.2 * i) for i in range(5)]
) + "".join("f %d %d %d\nf %d %d %d\n" % (4 * i + 1, 4 * i + 2, 4 * i + 3, 4 * i + 1, 4 * i + 3, 4 * i + 4)
            for i in range(5))


def box_obj():
    """A 1 m box open toward the camera (+z), two blocks inside: 34 triangles."""
    verts, faces = [], []

    def quad(a, b, c, d):
        base = len(verts) + 1
        verts.extend([a, b, c, d])
        faces.append((base, base + 1, base + 2))
        faces.append((base, base + 2, base + 3))

    def cuboid(x0, x1, y0, y1, z0, z1, inward):
        p = lambda x, y, z: (x, y, z)
        q = [(p(x0, y0, z0), p(x1, y0, z0), p(x1, y0, z1), p(x0, y0, z1)),  # floor/bottom
             (p(x0, y1, z0), p(x0, y1, z1), p(x1, y1, z1), p(x1, y1, z0)),  # ceiling/top
             (p(x0, y0, z0), p(x0, y1, z0), p(x1, y1, z0), p(x1, y0, z0)),  # back
             (p(x0, y0, z0), p(x0, y0, z1), p(x0, y1, z1), p(x0, y1, z0)),  # left
             (p(x1, y0, z0), p(x1, y1, z0), p(x1, y1, z1), p(x1, y0, z1)),  # right
             (p(x0, y0, z1), p(x1, y0, z1), p(x1, y1, z1), p(x0, y1, z1))]  # front
        for a, b, c, d in (q[:5] if inward else q):
            quad(*((a, d, c, b) if not inward else (a, b, c, d)))

    cuboid(-0.5, 0.5, -0.5, 0.5, -3.0, -2.0, inward=True)
    cuboid(-0.35, -0.05, -0.5, 0.1, -2.75, -2.45, inward=False)
    cuboid(0.05, 0.35, -0.5, -0.2, -2.5, -2.2, inward=False)
    return "".join("v %g %g %g\n" % v for v in verts) + "".join("f %d %d %d\n" % f for f in faces)


SCENE = """version = 1
seed = 1
[camera]
position_m = [0.0, 0.0, 0.0]
look_at_m = [0.0, 0.0, -1.0]
fov_deg = {fov}
resolution = [{res}, {res}]
spp = {spp}
sampling = "jittered"
[[light]]
type = "point"
power_w = 10.0
[[mesh]]
file = "{obj}"
albedo = 0.5
[integrator]
max_bounces = {bounces}
[film]
bin_width_opl_m = {width}
temporal_bins = {bins}
origin = "fixed"
start_opl_m = {start}
[sensor]
type = "homodyne"
waveform = "sine"
frequencies_hz = [{freqs}]
[output]
directory = "."
name = "case"
"""


def write_scene(folder, scene, res, spp, bins, lines):
    direct = scene == "steps"
    # Cover the paths: 8 m to 11 m of optical path for steps' first hits, 4 m to 20 m in the box.
    start, span = (7.9, 3.0) if direct else (3.9, 16.0)
    freqs = ", ".join("%ge6" % (30 * (k + 1)) for k in range(lines // 2))
    text = SCENE.format(fov=17.0 if direct else 26.0, res=res, spp=spp, obj=scene + ".obj",
                        bounces=1 if direct else 4, width=span / bins, bins=bins, start=start,
                        freqs=freqs)
    path = os.path.join(folder, "%s_%d_%d_%d_%d.toml" % (scene, res, spp, bins, lines))
    with open(path, "w") as f:
        f.write(text)
    return path


def render(binary, path, output):
    run = subprocess.run([binary, "render", path, "--tracer-output", output, "--out",
                          os.path.dirname(path) + "/out"], capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"{path}: {run.stderr}")
    host = 0.0
    for stage in ("trace", "modulate"):
        m = re.search(r"^\s+%s\s+\d+\s+([\d.]+)" % stage, run.stdout, re.M)
        host += float(m.group(1)) if m else 0.0
    phasors = "summed the phasors" in run.stdout
    tiles = int(re.search(r"(\d+) tile\(s\)", run.stdout).group(1))
    return host, phasors, tiles


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--bin", default="target/release/beatnote")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    binary = os.path.abspath(args.bin)
    folder = tempfile.mkdtemp(prefix="cost_model_")
    open(os.path.join(folder, "steps.obj"), "w").write(STEPS_OBJ)
    open(os.path.join(folder, "box.obj"), "w").write(box_obj())
    grid = list(itertools.product(["steps", "box"], [64, 256], [16, 256], [256, 4096], [2, 8]))
    if args.quick:
        grid = grid[::5]
    print("scene,res,spp,bins,lines,histograms_s,phasors_s,auto")
    data = []
    for scene, res, spp, bins, lines in grid:
        path = write_scene(folder, scene, res, spp, bins, lines)
        render(binary, path, "histograms")  # warm: compile the variants
        render(binary, path, "phasors")
        best = {"histograms": float("inf"), "phasors": float("inf")}
        tiles = {}
        for _ in range(args.rounds):
            for output in best:
                seconds, _, tiles[output] = render(binary, path, output)
                best[output] = min(best[output], seconds)
        auto = "phasors" if render(binary, path, "auto")[1] else "histograms"
        print("%s,%d,%d,%d,%d,%.4f,%.4f,%s" % (scene, res, spp, bins, lines, best["histograms"],
                                              best["phasors"], auto), flush=True)
        data.append((scene, res, spp, bins, lines, best["histograms"], best["phasors"],
                     tiles["histograms"] - tiles["phasors"]))
    # The model (OutputCosts in tracer_output.rs, its constants read from there) against
    # the measurements: its pick and what the pick lost against the faster output.
    costs = model_constants()
    worst = 0.0
    for scene, res, spp, bins, lines, h, p, _ in data:
        pick_phasors = model_phasors_pay(costs, scene, spp, bins, lines)
        lost = (p if pick_phasors else h) / min(h, p) - 1.0
        worst = max(worst, lost)
        print("# %s %d² %d spp %d bins %d lines: model picks %s, %+.0f %%" % (
            scene, res, spp, bins, lines, "phasors" if pick_phasors else "histograms", 100 * lost))
    print("# worst: %+.0f %%" % (100 * worst))


def model_constants():
    """The cost model's constants, as tracer_output.rs defines them."""
    here = os.path.dirname(os.path.abspath(__file__))
    text = open(os.path.join(here, "../../crates/beatnote-gpu/src/render/tracer_output.rs")).read()
    return {name: float(value) for name, value in
            re.findall(r"pub const (\w+_S|HISTOGRAM_MARGIN): f64 = ([\d.e+-]+);", text)}


def model_phasors_pay(c, scene, spp, bins, lines):
    """OutputCosts::estimate per pixel for the generated scenes (one light)."""
    bounces = 1 if scene == "steps" else 4
    contributions = spp * bounces
    b = bins + 1
    used = b if bounces > 1 else 2
    scatter = c["SCATTER_BIN_S"] * min(b, 8192) / 4096 if bounces > 1 else 0.0
    histograms = (contributions * (c["BIN_S"] + scatter) + b * c["CLEAR_BIN_S"]
                  + used * lines * c["MODULATE_BIN_LINE_S"])
    phasors = contributions * max(lines - 1, 0) * c["PHASE_LINE_S"]
    return histograms >= c["HISTOGRAM_MARGIN"] * phasors


if __name__ == "__main__":
    main()
