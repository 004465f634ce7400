"""What a render returns: shapes and dtypes, the stage table, contexts, the GIL
released while the GPU works, spectrum and compare."""

import threading
import time

import numpy as np
import pytest

import beatnote


def test_shapes_and_dtypes(scene, context):
    r = beatnote.render(scene, save_frames=True, save_transient=True, context=context)
    h, w = 8, 12
    assert (r.height, r.width) == (h, w)
    for name in ["Z", "Z_truth", "path_m", "phase_rad", "amplitude"]:
        a = getattr(r, name)
        assert a.shape == (h, w) and a.dtype == np.float32, name
        assert a.flags.c_contiguous
    assert r.valid.shape == (h, w) and r.valid.dtype == np.bool_
    assert r.frames.shape == (2, 4, h, w) and r.frames.dtype == np.float32
    assert len(r.frame_target_hz) == 2
    assert sorted(r.frame_target_hz) == pytest.approx([30e6, 40e6])
    assert r.transient.shape == (h, w, 16 + 1, 2) and r.transient.dtype == np.float32
    assert r.transient_origin.shape == (h, w) and r.transient_origin.dtype == np.float64
    # Every pixel sees the plane: its origin is just below the path of its first hit.
    assert np.all(np.isfinite(r.transient_origin))
    assert np.all(np.abs(r.transient_origin - 2 * r.Z_truth) < 1.0)
    # Invalid pixels hold 0, as in the EXR.
    assert np.all(r.Z[~r.valid] == 0)


def test_frames_and_transient_only_when_asked(scene, context):
    r = beatnote.render(scene, context=context)
    assert r.frames is None and r.transient is None and r.transient_origin is None


def test_stats_are_the_stage_table(scene, context):
    r = beatnote.render(scene, context=context)
    s = r.stats
    for stage in ["bvh", "trace", "modulate", "decode", "write"]:
        assert stage in s["stages"], stage
    trace = s["stages"]["trace"]
    assert trace["dispatches"] >= 1 and trace["host_s"] > 0 and trace["device_mib"] > 0
    assert s["stages"]["bvh"]["dispatches"] is None
    assert s["paths"] == 8 * 12 * 2
    assert s["valid_pixels"] == int(r.valid.sum())
    assert s["strategy"] in ("cpu-adapter", "gpu")
    assert s["adapter"] == context.adapter
    assert "trace" in r.stage_table and "dispatches" in r.stage_table
    assert r.warnings == [] or all(isinstance(w, str) for w in r.warnings)
    assert r.scene.to_toml() == scene.to_toml()


def test_overrides_do_not_touch_the_scene_given(scene, context):
    r = beatnote.render(scene, spp=3, seed=8, context=context)
    assert r.scene.spp == 3 and r.scene.seed == 8
    assert r.stats["paths"] == 8 * 12 * 3
    assert scene.spp == 2 and scene.seed == 3


def test_a_path_renders_like_its_scene(scene, scene_path, context):
    a = beatnote.render(scene_path, context=context)
    b = beatnote.render(scene, context=context)
    assert np.array_equal(a.Z, b.Z) and np.array_equal(a.valid, b.valid)


def test_the_default_context_and_a_context_give_the_same_render(scene, context):
    assert context.adapter in beatnote.adapters()
    a = beatnote.render(scene)
    b = beatnote.render(scene, context=context)
    assert a.Z.tobytes() == b.Z.tobytes()


def test_the_gil_is_released_while_the_gpu_works(scene, context):
    # Long enough (about a second on lavapipe) that the ticks below mean something.
    scene.update({"camera.resolution": [128, 96], "camera.spp": 4096})
    done = threading.Event()
    result = {}

    def work() -> None:
        result["render"] = beatnote.render(scene, context=context)
        done.set()

    thread = threading.Thread(target=work)
    ticks = 0
    start = time.perf_counter()
    thread.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    seconds = time.perf_counter() - start
    thread.join()
    assert result["render"].valid.any()
    # This thread kept running all along: about one tick per 1-2 ms of the render.
    assert seconds > 0.05, seconds
    assert ticks > 0.2 * seconds / 0.002, (ticks, seconds)


def test_progress_reports_the_fraction_done(scene, context):
    seen = []
    beatnote.render(scene, context=context, progress=seen.append)
    assert seen and seen[-1] == pytest.approx(1.0)
    assert seen == sorted(seen) and all(0.0 <= f <= 1.0 for f in seen)


def test_spectrum_is_the_cli_report(scene, scene_path, cli):
    text = beatnote.spectrum(scene)
    assert text == cli("spectrum", scene_path).stdout
    assert "30" in text and "MHz" in text


def test_compare_a_render_with_itself_and_with_another_seed(scene, context, tmp_path):
    a = beatnote.render(scene, seed=1, context=context)
    b = beatnote.render(scene, seed=2, context=context)
    same = beatnote.compare(a, a, max_rmse=0.0)
    assert same.passed is True and same.rmse == 0.0 and same.violations == []
    assert same.compared == int(a.valid.sum())
    unchecked = beatnote.compare(a, b)
    assert unchecked.passed is None and unchecked.rmse > 0
    failed = beatnote.compare(a, b, max_rmse=1e-9, diff=tmp_path / "diff.png")
    assert failed.passed is False and "rmse" in failed.violations[0]
    assert (tmp_path / "diff.png").stat().st_size > 0
    assert failed.diff.shape == (8, 12)
    assert "rmse" in failed.report
    # Paths and renders mix: a written EXR compares equal to its render.
    a.write(tmp_path / "a")
    assert beatnote.compare(tmp_path / "a" / "tiny.exr", a, max_abs=0.0).passed is True
