"""Scenes as objects: the document loads as written, every edit is validated by the
scene parser, and edits round-trip through TOML."""

import copy
import pickle
from pathlib import Path

import numpy as np
import pytest

import beatnote


def test_an_unedited_scene_gives_its_file_back(scene: beatnote.Scene, scene_path: Path):
    assert scene.to_toml() == scene_path.read_text()
    assert scene.source == scene_path
    assert scene.base_dir == scene_path.parent.resolve()


def test_typed_properties_read_the_resolved_scene(scene: beatnote.Scene):
    assert scene.resolution == (12, 8)
    assert (scene.width, scene.height) == (12, 8)
    assert scene.spp == 2 and scene.seed == 3
    assert scene.fov_deg == 50.0
    assert scene.position_m == (0.0, 0.0, 0.0)
    assert scene.look_at_m == (0.0, 0.0, -1.0)
    assert scene.up == (0.0, 1.0, 0.0)
    assert scene.sampling == "jittered"
    assert scene.max_bounces >= 1
    assert scene.output_name == "tiny"
    assert scene.triangles == 2


# Every group of fields a user sweeps, each through its dotted path.
EDITS = {
    "camera.position_m": [0.1, 0.0, 0.2],
    "camera.look_at_m": [0.0, 0.1, -1.0],
    "camera.fov_deg": 42.5,
    "camera.resolution": [10, 6],
    "camera.spp": 3,
    "light[0].power_w": 2.5,
    "light[0].position_m": [0.05, 0.0, 0.0],
    "mesh[0].translation_m": [0.0, 0.0, -3.0],
    "mesh[0].rotation_deg": [10.0, 5.0, 0.0],
    "mesh[0].albedo": 0.25,
    "film.temporal_bins": 24,
    "film.bin_width_opl_m": 5e-3,
    "sensor.frequencies_hz": [20e6, 35e6],
    "sensor.photon.f_number": 2.8,
    "sensor.noise.shot": False,
    "integrator.max_bounces": 2,
    "seed": 99,
}


def test_edits_round_trip_through_toml(scene: beatnote.Scene, scene_dir: Path):
    for path, value in EDITS.items():
        scene[path] = value
    for path, value in EDITS.items():
        assert scene[path] == value, path
    text = scene.to_toml()
    again = beatnote.Scene.from_toml(text, base_dir=scene_dir)
    assert again.to_toml() == text
    for path, value in EDITS.items():
        assert again[path] == value, path
    assert again.resolution == (10, 6) and again.spp == 3 and again.seed == 99
    assert again.max_bounces == 2
    # The comments of the file survive the edits.
    assert "# The Python tests' scene" in text
    assert "# horizontal" in text and "# at the camera" in text
    # A float keeps its exact value through the text.
    scene["camera.fov_deg"] = 0.1 + 0.2
    assert beatnote.Scene.from_toml(scene.to_toml(), base_dir=scene_dir).fov_deg == 0.1 + 0.2


def test_typed_setters_edit_the_document(scene: beatnote.Scene):
    scene.fov_deg = 30
    scene.resolution = (6, 4)
    scene.position_m = (0, 0, 0.5)
    scene.up = [0.0, 1.0, 0.1]
    scene.seed = 12
    scene.update({"camera.sampling": "center", "camera.spp": 1})
    assert scene["camera.fov_deg"] == 30.0 and isinstance(scene["camera.fov_deg"], float)
    assert scene["camera.resolution"] == [6, 4]
    assert scene["camera.position_m"] == [0.0, 0.0, 0.5]
    assert scene.up == (0.0, 1.0, 0.1) and scene.seed == 12
    assert scene.sampling == "center" and scene.spp == 1


def test_an_int_replacing_a_float_stays_a_float_and_numpy_values_are_accepted(scene):
    scene["camera.fov_deg"] = 40
    assert "fov_deg = 40.0" in scene.to_toml()
    scene["mesh[0].translation_m"] = np.array([0.0, 0.0, -2.5])
    scene["light[0].power_w"] = np.float32(1.5)
    scene["camera.spp"] = np.int64(3)
    scene["sensor.noise.shot"] = np.bool_(False)
    assert scene["mesh[0].translation_m"] == [0.0, 0.0, -2.5]
    assert scene["light[0].power_w"] == 1.5 and scene.spp == 3
    assert scene["sensor.noise.shot"] is False


def test_an_invalid_edit_raises_and_leaves_the_scene_as_it_was(scene: beatnote.Scene):
    before = scene.to_toml()
    with pytest.raises(beatnote.SceneError) as e:
        scene["camera.fov_deg"] = 200
    assert e.value.field == "camera.fov_deg"
    assert "200 must be in (0, 180) degrees" in str(e.value)
    assert scene.to_toml() == before and scene.fov_deg == 50.0
    # Fields that must change together: the pair is validated once.
    with pytest.raises(beatnote.SceneError) as e:
        scene.update({"camera.sampling": "center", "camera.spp": 4})
    assert e.value.field == "camera.sampling"
    assert scene.to_toml() == before


def test_deleting_a_key_brings_its_default_back(scene: beatnote.Scene):
    del scene["camera.spp"]
    assert scene.spp == 1
    assert "camera.spp" not in scene and "camera.fov_deg" in scene
    scene["camera.up"] = None
    assert scene.up == (0.0, 1.0, 0.0) and "camera.up" not in scene


def test_lights_and_tables_can_be_added_and_removed(scene: beatnote.Scene):
    scene["light[1]"] = {"type": "spot", "power_w": 0.5, "cutoff_angle_deg": 30.0}
    assert scene["light[1].type"] == "spot"
    # The new entry stands after the first, before the meshes.
    assert scene.to_toml().split("[[mesh]]")[0].count("[[light]]") == 2
    del scene["light[1]"]
    assert scene.to_toml().count("[[light]]") == 1
    # A table the file does not have is created.
    scene["integrator.rr_start_bounce"] = 3
    assert scene["integrator"]["rr_start_bounce"] == 3
    assert "[integrator]" in scene.to_toml()
    # A whole table read back as a dict.
    assert scene["sensor.photon"] == {"pixel_pitch_m": 10e-6, "f_number": 2.0}
    assert isinstance(scene["light"], list) and scene["light"][0]["power_w"] == 1.0


def test_copies_and_pickles_are_independent(scene: beatnote.Scene):
    other = scene.copy()
    other.fov_deg = 20
    assert scene.fov_deg == 50.0
    assert copy.deepcopy(scene).to_toml() == scene.to_toml()
    restored = pickle.loads(pickle.dumps(other))
    assert restored.to_toml() == other.to_toml() and restored.fov_deg == 20.0
    assert restored.base_dir == scene.base_dir and restored.source == scene.source


def test_an_edit_reaches_the_render(scene: beatnote.Scene, context):
    near = beatnote.render(scene, context=context)
    scene["mesh[0].translation_m"] = [0.0, 0.0, -3.0]
    far = beatnote.render(scene, context=context)
    middle = (4, 6)
    assert far.Z_truth[middle] - near.Z_truth[middle] == pytest.approx(1.0, abs=0.05)


def test_from_toml_names_the_text_and_resolves_paths_from_base_dir(scene_dir: Path):
    text = (scene_dir / "tiny.toml").read_text().replace('name = "tiny"\n', "")
    s = beatnote.Scene.from_toml(text, base_dir=scene_dir, name="sweep.toml")
    assert s.output_name == "sweep" and s.source is None
    with pytest.raises(beatnote.SceneError) as e:
        beatnote.Scene.from_toml(text, base_dir=scene_dir / "nowhere", name="sweep.toml")
    assert e.value.field == "mesh[0].file"
    assert str(e.value).startswith("sweep.toml:")
