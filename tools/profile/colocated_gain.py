#!/usr/bin/env python3
"""What the co-located light's exact shortcut saves on every scene of scenes/ (or those
given): each scene rendered as is (light at the pinhole: no shadow ray from a camera
ray's hit) against a copy with the light 1 µm aside (the plain path: one shadow ray a
hit), alternating, warm (one render of each first), fastest of ROUNDS and the range, for
the trace stage's GPU seconds and the whole process.

    tools/profile/colocated_gain.py [--rounds 3] [--bin target/release/beatnote] [SCENE ...]
"""
import argparse
import glob
import os
import re
import subprocess
import sys
import tempfile
import time


def aside_copy(path):
    """The scene with its first light 1 µm aside of the camera, written next to it (its
    meshes resolve the same); the copy's path."""
    text = open(path).read()
    camera = re.search(r"\[camera\][^\[]*?position_m\s*=\s*\[([^\]]*)\]", text, re.S)
    position = [float(v) for v in camera.group(1).split(",")]
    position[0] += 1e-6
    light = re.search(r"\[\[light\]\]\n", text)
    if re.search(r"\[\[light\]\][^\[]*?\n\s*position_m", text, re.S):
        sys.exit(f"{path}: its light has a position_m already")
    edited = (text[: light.end()] + "position_m = [%r, %r, %r]\n" % tuple(position)
              + text[light.end():])
    fd, copy = tempfile.mkstemp(suffix=".toml", prefix=".aside_", dir=os.path.dirname(path))
    with os.fdopen(fd, "w") as f:
        f.write(edited)
    return copy


def render(binary, scene, out):
    start = time.perf_counter()
    run = subprocess.run([binary, "render", scene, "--out", out], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if run.returncode != 0:
        sys.exit(f"{scene}: {run.stderr}")
    trace = re.search(r"^\s+trace\s+\d+\s+[\d.]+\s+([\d.]+)", run.stdout, re.M)
    return seconds, float(trace.group(1)) if trace else float("nan")


def span(values):
    return "%.4f (%.4f–%.4f)" % (min(values), min(values), max(values))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--bin", default="target/release/beatnote")
    ap.add_argument("scenes", nargs="*")
    args = ap.parse_args()
    scenes = args.scenes or sorted(glob.glob("scenes/**/*.toml", recursive=True))
    print("| scene | trace GPU s, light at pinhole | light 1 µm aside | ratio | whole render s, at pinhole | aside |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as out:
        for scene in scenes:
            aside = aside_copy(scene)
            try:
                times = {scene: [], aside: []}
                for s in times:
                    render(args.bin, s, out)
                for _ in range(args.rounds):
                    for s in times:
                        times[s].append(render(args.bin, s, out))
            finally:
                os.remove(aside)
            a, b = times[scene], times[aside]
            ta, tb = [t for _, t in a], [t for _, t in b]
            print("| %s | %s | %s | %.2f× | %s | %s |" % (
                scene, span(ta), span(tb), min(tb) / min(ta),
                span([w for w, _ in a]), span([w for w, _ in b])))


if __name__ == "__main__":
    main()
