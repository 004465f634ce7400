"""100 renders in a loop do not grow the process: every array, device buffer and
transient of a render is freed with it."""

import ctypes
import ctypes.util
import gc
import os
import sys

import pytest

import beatnote

# A render whose own memory is large enough to see: its transient alone is
# 64 × 48 × 257 × 2 float32 = 6.3 MB (and as much again on the device).
RESOLUTION = [64, 48]
BINS = 256
TRANSIENT_MB = 64 * 48 * (BINS + 1) * 2 * 4 / 1e6
# What 100 renders may add, MB: far below what any one of them holds if it leaked
# (630 MB of transients alone), above the allocator's noise.
TOLERANCE_MB = 30.0

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="reads /proc/self/statm"
)


def rss_mb() -> float:
    """Resident memory now, after returning freed heap to the system (glibc keeps it)."""
    gc.collect()
    libc = ctypes.util.find_library("c")
    if libc:
        trim = getattr(ctypes.CDLL(libc), "malloc_trim", None)
        if trim is not None:
            trim(0)
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


@pytest.fixture
def big_scene(scene):
    scene.update(
        {"camera.resolution": RESOLUTION, "camera.spp": 1, "film.temporal_bins": BINS}
    )
    return scene


def render(scene, context):
    r = beatnote.render(scene, save_transient=True, context=context)
    assert r.transient.nbytes / 1e6 == pytest.approx(TRANSIENT_MB)
    return r


def test_a_hundred_renders_do_not_grow_memory(big_scene, context):
    for _ in range(5):  # pipelines, allocator pools, numpy's caches
        render(big_scene, context)
    before = rss_mb()
    for _ in range(100):
        r = render(big_scene, context)
        del r
    growth = rss_mb() - before
    print(f"RSS growth over 100 renders: {growth:+.1f} MB (tolerance {TOLERANCE_MB} MB)")
    assert growth < TOLERANCE_MB


def test_the_measurement_sees_renders_that_are_kept(big_scene, context):
    """The control: keeping ten renders, a leak of ten, exceeds the tolerance."""
    for _ in range(2):
        render(big_scene, context)
    before = rss_mb()
    kept = [render(big_scene, context) for _ in range(10)]
    growth = rss_mb() - before
    print(f"RSS growth with 10 renders kept: {growth:+.1f} MB")
    assert growth > TOLERANCE_MB, growth
    assert growth > 0.8 * 10 * TRANSIENT_MB, growth
    del kept
