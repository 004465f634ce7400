#!/usr/bin/env python3
"""The transport benchmark's two scenes in Mitsuba 3 + mitransient, timed on this machine.

The speed target of issue 3 compares beatnote's trace stage on lavapipe with
mitransient's LLVM (CPU) backend *on the same machine*. This script rebuilds scenes (a)
and (b) of `crates/beatnote-gpu/benches/transport.rs` (geometry from
`beatnote_transport::test_scenes`, rebuilt here triangle for triangle) and renders them
with mitransient's `transient_path`, printing paths/s and peak memory in the same shape
as the bench binary, so both can be run back to back on one idle machine:

    pip install mitsuba==3.9.1 mitransient==1.3.1
    apt-get install libllvm19     # drjit's LLVM backend; Debian 12's default LLVM 15
                                  # aborts on drjit's kernels ("Cannot select: fminimum")
    python3 tools/reference/mitransient_bench.py            # (a) and (b), 1024 spp
    python3 tools/reference/mitransient_bench.py --only b --spp 256 --repeat 3

Matching choices: 128x128 pixels, box pixel filter, independent sampler; one isotropic
point light at the camera; Lambertian albedos as in test_scenes; beatnote's
`max_bounces` = n is Mitsuba's `max_depth` = n + 1 (depth 1 is the emitter seen
directly); Russian roulette for (b) from `rr_depth` = 3, beatnote's rr_start_bounce (the
two may count depth one apart; not checked path by path); 1 mm bins,
2048 for (a), 8192 for (b), starting just before the first returns (beatnote's
histogram starts at each pixel's first hit). Each render runs in a fresh process
(peak memory is per process) after a warm-up render in that process at 1 spp, so
drjit's one-time JIT compilation of the kernels is not timed, as beatnote's warm-up
render pays its pipeline setup.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time


def quad(a, b, c, d):
    return [[a, b, c], [a, c, d]]


def cuboid(lo, hi):
    def p(x, y, z):
        return (hi[0] if x else lo[0], hi[1] if y else lo[1], hi[2] if z else lo[2])

    f, t = False, True
    return (
        quad(p(f, f, f), p(t, f, f), p(t, t, f), p(f, t, f))
        + quad(p(f, f, t), p(f, t, t), p(t, t, t), p(t, f, t))
        + quad(p(f, f, f), p(f, t, f), p(f, t, t), p(f, f, t))
        + quad(p(t, f, f), p(t, f, t), p(t, t, t), p(t, t, f))
        + quad(p(f, f, f), p(f, f, t), p(t, f, t), p(t, f, f))
        + quad(p(f, t, f), p(t, t, f), p(t, t, t), p(f, t, t))
    )


def blocks_plane():
    """test_scenes::blocks_plane(128, 128, spp, 2): (triangles, albedo) per mesh."""
    plane = quad((-2, -2, -2), (2, -2, -2), (2, 2, -2), (-2, 2, -2))
    blocks = []
    for k in range(8):
        x = -0.9 + 0.6 * (k % 4)
        y = -0.4 if k < 4 else 0.3
        h = 0.05 + 0.05 * k
        blocks += cuboid((x - 0.15, y - 0.15, -2.0), (x + 0.15, y + 0.15, -2.0 + h))
    return [(plane, 0.5), (blocks, 0.7)], 60.0


def cornell_box():
    """test_scenes::cornell_box(128, 128, spp, 4)."""
    z0, z1 = -2.5, -4.5
    walls = (
        quad((-1, -1, z0), (1, -1, z0), (1, -1, z1), (-1, -1, z1))
        + quad((-1, 1, z0), (-1, 1, z1), (1, 1, z1), (1, 1, z0))
        + quad((-1, -1, z1), (1, -1, z1), (1, 1, z1), (-1, 1, z1))
    )
    left = quad((-1, -1, z0), (-1, -1, z1), (-1, 1, z1), (-1, 1, z0))
    right = quad((1, -1, z0), (1, 1, z0), (1, 1, z1), (1, -1, z1))
    blocks = cuboid((-0.7, -1.0, -4.2), (-0.1, 0.2, -3.6)) + cuboid(
        (0.15, -1.0, -3.5), (0.7, -0.4, -2.95)
    )
    return [(walls, 0.7), (left, 0.5), (right, 0.5), (blocks, 0.7)], 45.0


CASES = {
    # name: (scene, beatnote max_bounces, bins, start_opl_m)
    "a": (blocks_plane, 1, 2048, 3.9),
    "b": (cornell_box, 4, 8192, 4.9),
}


def write_obj(path, triangles):
    with open(path, "w") as f:
        for tri in triangles:
            for v in tri:
                f.write("v %r %r %r\n" % tuple(float(c) for c in v))
        for i in range(len(triangles)):
            f.write("f %d %d %d\n" % (3 * i + 1, 3 * i + 2, 3 * i + 3))


def render_once(case, spp, variant):
    """Renders one case in this process; returns a dict of measurements."""
    import mitsuba as mi

    mi.set_variant(variant)
    import drjit as dr
    import mitransient  # noqa: F401  (registers the transient plugins)

    build, bounces, bins, start_opl = CASES[case]
    meshes, fov = build()
    scene = {
        "type": "scene",
        "integrator": {
            "type": "transient_path",
            "max_depth": bounces + 1,
            "rr_depth": 3 if bounces > 1 else 5,
            "camera_unwarp": False,
        },
        "sensor": {
            "type": "perspective",
            "fov": fov,
            "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(
                origin=[0, 0, 0], target=[0, 0, -1], up=[0, 1, 0]
            ),
            "sampler": {"type": "independent", "sample_count": spp},
            "film": {
                "type": "transient_hdr_film",
                "width": 128,
                "height": 128,
                "rfilter": {"type": "box"},
                "temporal_bins": bins,
                "bin_width_opl": 1e-3,
                "start_opl": start_opl,
            },
        },
        "light": {"type": "point", "position": [0, 0, 0], "intensity": 1.0},
    }
    triangles = 0
    with tempfile.TemporaryDirectory(prefix="mitransient_bench_") as tmp:
        for i, (tris, albedo) in enumerate(meshes):
            path = os.path.join(tmp, f"mesh{i}.obj")
            write_obj(path, tris)
            triangles += len(tris)
            scene[f"mesh{i}"] = {
                "type": "obj",
                "filename": path,
                "face_normals": True,
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": albedo}},
            }
        scene = mi.load_dict(scene)

    def render(n):
        steady, transient = mi.render(scene, spp=n)
        dr.eval(steady, transient)
        dr.sync_thread()
        return steady

    render(1)  # warm-up: drjit compiles (and caches) the kernels
    t0 = time.perf_counter()
    steady = render(spp)
    seconds = time.perf_counter() - t0
    # The steady image's mean: a check that the scene rendered (lit, in view).
    steady_mean = float(steady.numpy().mean())
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "case": case,
        "spp": spp,
        "bounces": bounces,
        "bins": bins,
        "triangles": triangles,
        "seconds": seconds,
        "paths_per_s": 128 * 128 * spp / seconds,
        "peak_rss_mib": peak_mib,
        "steady_mean": steady_mean,
        "variant": variant,
    }


def newest_libllvm():
    """The newest system libLLVM of version 16 or later (drjit loads it at run time)."""
    import glob
    import re

    found = []
    for path in glob.glob("/usr/lib/x86_64-linux-gnu/libLLVM*.so*") + glob.glob("/usr/lib/llvm-*/lib/libLLVM*.so*"):
        m = re.search(r"libLLVM(?:-|\.so\.)(\d+)", path)
        if m and int(m.group(1)) >= 16:
            found.append((int(m.group(1)), path))
    return max(found)[1] if found else None


def _versions():
    import importlib.metadata as md

    return {p: md.version(p) for p in ("mitsuba", "drjit", "mitransient")}


def run():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="a,b", help="cases, comma-separated: a, b")
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=1, help="renders per case; the fastest is kept")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(render_once(args.child, args.spp, args.variant)))
        return
    cpu = next(
        (l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")),
        "unknown CPU",
    )
    v = _versions()
    env = dict(os.environ)
    if "DRJIT_LIBLLVM_PATH" not in env:
        llvm = newest_libllvm()
        if llvm is None:
            sys.exit("no libLLVM >= 16 found: apt-get install libllvm19, or set DRJIT_LIBLLVM_PATH")
        env["DRJIT_LIBLLVM_PATH"] = llvm
    print(
        f"mitsuba {v['mitsuba']}, drjit {v['drjit']}, mitransient {v['mitransient']}, "
        f"{args.variant}, {os.path.basename(env['DRJIT_LIBLLVM_PATH'])} | host: {os.cpu_count()} CPUs, {cpu} | load {os.getloadavg()[0]:.2f}"
    )
    for case in args.only.split(","):
        runs = []
        for _ in range(args.repeat):
            out = subprocess.run(
                [sys.executable, __file__, "--child", case, "--spp", str(args.spp), "--variant", args.variant],
                check=True,
                capture_output=True,
                text=True,
                env=env,
            ).stdout
            runs.append(json.loads(out.strip().splitlines()[-1]))
        best = min(runs, key=lambda r: r["seconds"])
        print(
            f"({case}) 128x128 {args.spp:>5} spp {best['bounces']:>2} bnc {best['bins']:>5} bins "
            f"{best['triangles']:>4} tris | render {best['seconds']:7.3f}s {best['paths_per_s']:9.3e} paths/s "
            f"| peak RSS {max(r['peak_rss_mib'] for r in runs):8.1f} MiB | steady mean {best['steady_mean']:.3e} | fastest of {len(runs)}: "
            + ", ".join(f"{r['seconds']:.3f}" for r in runs)
        )


if __name__ == "__main__":
    run()
