"""The module renders what the command line renders: for the same scene file, seed and
spp, every array equals the EXR `beatnote render` writes, bit for bit, and
`Render.write` writes the very same files."""

from pathlib import Path

import numpy as np

import beatnote

CHANNELS = ["Z", "Z_truth", "path_m", "phase_rad", "amplitude"]


def bits(a: np.ndarray) -> np.ndarray:
    """The array's raw bits: equal bits, not merely equal values (-0.0 vs 0.0, NaNs)."""
    return np.ascontiguousarray(a).view(np.uint8)


def test_arrays_equal_the_cli_exr_bit_for_bit(scene_path: Path, tmp_path: Path, cli, context):
    cli("render", scene_path, "--seed", 7, "--spp", 4, "--save-frames", "--out", tmp_path / "cli")
    r = beatnote.render(scene_path, seed=7, spp=4, save_frames=True, context=context)
    exr = beatnote.read_exr(tmp_path / "cli" / "tiny.exr")
    assert sorted(exr) == sorted(CHANNELS + ["valid"])
    for name in CHANNELS:
        assert bits(getattr(r, name)).tobytes() == bits(exr[name]).tobytes(), name
    assert np.array_equal(r.valid, exr["valid"] == 1.0)
    assert set(np.unique(exr["valid"])) <= {0.0, 1.0}
    # The render is not trivial: most pixels decode, and the depths vary over the tilt.
    assert r.valid.mean() > 0.5
    assert np.ptp(r.Z[r.valid]) > 0.1
    frames = beatnote.read_exr(tmp_path / "cli" / "tiny_frames.exr")
    m, k = r.frames.shape[:2]
    assert (m, k) == (2, 4)
    for i in range(m):
        for j in range(k):
            assert bits(r.frames[i, j]).tobytes() == bits(frames[f"m{i}.f{j:02}"]).tobytes()
    attributes = beatnote.read_exr_attributes(tmp_path / "cli" / "tiny.exr")
    assert r.attributes == attributes
    assert attributes["beatnote.seed"] == "7" and attributes["beatnote.spp"] == "4"


def test_write_writes_the_files_the_cli_writes_byte_for_byte(
    scene_path: Path, tmp_path: Path, cli, context
):
    cli(
        "render", scene_path, "--seed", 11, "--save-frames", "--save-transient",
        "--out", tmp_path / "cli",
    )
    r = beatnote.render(
        scene_path, seed=11, save_frames=True, save_transient=True, context=context
    )
    written = r.write(tmp_path / "py")
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == sorted(Path(p).name for p in written)
    assert names == [
        "tiny.exr", "tiny.png", "tiny_frames.exr", "tiny_transient.npy",
        "tiny_transient_origin.npy",
    ]
    for name in names:
        cli_bytes = (tmp_path / "cli" / name).read_bytes()
        assert (tmp_path / "py" / name).read_bytes() == cli_bytes, name
    # The transient arrays are the .npy files' arrays.
    histogram = np.load(tmp_path / "cli" / "tiny_transient.npy")
    origin = np.load(tmp_path / "cli" / "tiny_transient_origin.npy")
    assert bits(r.transient).tobytes() == bits(histogram).tobytes()
    assert bits(r.transient_origin).tobytes() == bits(origin).tobytes()
    assert histogram[..., 0].sum() > 0


def test_an_edited_scene_renders_as_its_toml_does_on_the_command_line(
    scene: beatnote.Scene, scene_dir: Path, tmp_path: Path, cli, context
):
    scene["mesh[0].translation_m"] = [0.0, 0.1, -2.5]
    scene["light[0].power_w"] = 2.0
    scene.fov_deg = 40
    edited = scene_dir / "edited.toml"
    edited.write_text(scene.to_toml())
    cli("render", edited, "--out", tmp_path / "cli")
    r = beatnote.render(scene, context=context)
    exr = beatnote.read_exr(tmp_path / "cli" / "tiny.exr")
    for name in CHANNELS:
        assert bits(getattr(r, name)).tobytes() == bits(exr[name]).tobytes(), name


def test_the_same_seed_gives_the_same_bits_and_another_seed_other_bits(scene, context):
    a = beatnote.render(scene, seed=5, context=context)
    b = beatnote.render(scene, seed=5, context=context)
    c = beatnote.render(scene, seed=6, context=context)
    assert bits(a.Z).tobytes() == bits(b.Z).tobytes()
    assert bits(a.amplitude).tobytes() == bits(b.amplitude).tobytes()
    assert bits(a.amplitude).tobytes() != bits(c.amplitude).tobytes()
