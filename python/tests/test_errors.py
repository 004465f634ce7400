"""Every way a call can fail raises an exception whose message says what is wrong and
how to fix it: for scenes, the scene file's own message and field."""

from pathlib import Path

import numpy as np
import pytest

import beatnote


def test_scene_errors_carry_the_parser_message_field_and_location(scene):
    with pytest.raises(beatnote.SceneError) as e:
        scene["camera.resolution"] = [0, 8]
    assert isinstance(e.value, ValueError)
    assert e.value.field == "camera.resolution"
    assert e.value.location.startswith(str(scene.source) + ":")
    assert str(e.value) == (
        f"{e.value.location}: camera.resolution: [0, 8]: width and height must each be "
        "at least 1 pixel"
    )


def test_an_unknown_key_gets_the_nearest_valid_one(scene):
    with pytest.raises(beatnote.SceneError, match="did you mean `fov_deg`") as e:
        scene["camera.fov_dg"] = 40.0
    assert e.value.field.startswith("camera")


def test_a_value_of_the_wrong_type_names_what_is_expected(scene):
    with pytest.raises(beatnote.SceneError) as e:
        scene["light[0].power_w"] = "bright"
    assert e.value.field == "light[0].power_w"


def test_a_missing_mesh_names_the_entry(scene):
    with pytest.raises(beatnote.SceneError, match="cannot load mesh") as e:
        scene["mesh[0].file"] = "missing.obj"
    assert e.value.field == "mesh[0].file"


def test_loading_a_missing_file(tmp_path: Path):
    with pytest.raises(beatnote.SceneError, match="cannot read scene file") as e:
        beatnote.Scene.load(tmp_path / "none.toml")
    assert e.value.field is None and e.value.location is None


def test_text_that_is_not_toml_or_has_no_version():
    with pytest.raises(beatnote.SceneError, match="TOML syntax error") as e:
        beatnote.Scene.from_toml("version = 1\n[camera\n", name="bad.toml")
    assert e.value.location.startswith("bad.toml:2:")
    with pytest.raises(beatnote.SceneError, match="start the file with `version = 1`") as e:
        beatnote.Scene.from_toml("seed = 1\n")
    assert e.value.field == "version"


def test_render_overrides_are_validated_as_the_file_is(scene, context):
    with pytest.raises(beatnote.SceneError, match="0 samples per pixel") as e:
        beatnote.render(scene, spp=0, context=context)
    assert e.value.field == "camera.spp"
    with pytest.raises(beatnote.SceneError) as e:
        beatnote.render(scene, seed=-1, context=context)
    assert e.value.field == "seed"
    with pytest.raises(ValueError, match="64-bit signed"):
        beatnote.render(scene, seed=2**64, context=context)
    scene.update({"camera.sampling": "center", "camera.spp": 1})
    with pytest.raises(beatnote.SceneError, match='"center" with spp = 4') as e:
        beatnote.render(scene, spp=4, context=context)
    assert e.value.field == "camera.sampling"


def test_paths_that_do_not_lead_anywhere(scene):
    with pytest.raises(ValueError, match="keys joined by dots"):
        scene["camera..fov_deg"]
    with pytest.raises(ValueError, match="not an index"):
        scene["mesh[x].albedo"]
    with pytest.raises(KeyError, match="no camera.aperture_diameter_m"):
        scene["camera.aperture_diameter_m"]
    with pytest.raises(KeyError, match="no mesh\\[4\\]"):
        scene["mesh[4].albedo"]
    with pytest.raises(IndexError, match="no mesh\\[3\\]"):
        scene["mesh[3].albedo"] = 0.3
    with pytest.raises(KeyError, match="holds a value"):
        scene["camera.fov_deg.x"] = 1
    with pytest.raises(KeyError):
        del scene["camera.aperture_diameter_m"]


def test_values_without_a_toml_form(scene):
    with pytest.raises(TypeError, match="has no TOML form"):
        scene["camera.fov_deg"] = object()
    with pytest.raises(TypeError, match="None has no TOML form"):
        scene["camera.position_m"] = [0.0, None, 0.0]
    with pytest.raises(TypeError, match="give a dict"):
        scene["light[0]"] = 3


def test_render_of_something_that_is_not_a_scene(context):
    with pytest.raises(TypeError, match="beatnote.Scene or the path"):
        beatnote.render(42, context=context)


def test_an_adapter_that_is_not_there():
    with pytest.raises(beatnote.RenderError, match="no adapter matches `no-such-gpu`"):
        beatnote.Context(adapter="no-such-gpu")


def test_a_render_that_cannot_fit_is_refused_before_it_starts(scene, context):
    scene.resolution = (40000, 40000)
    with pytest.raises(beatnote.RenderError) as e:
        beatnote.render(scene, save_frames=True, context=context)
    assert isinstance(e.value, RuntimeError)
    assert "camera.resolution [40000, 40000]" in str(e.value)
    assert "reduce camera.resolution" in str(e.value)


def test_an_exception_from_progress_stops_the_render(scene, context):
    calls = []

    def progress(fraction: float) -> None:
        calls.append(fraction)
        raise ValueError("stop here")

    scene.update({"camera.resolution": [48, 32], "camera.spp": 64})
    with pytest.raises(ValueError, match="stop here"):
        beatnote.render(scene, context=context, progress=progress)
    assert len(calls) == 1


def test_write_into_a_path_that_is_a_file(scene, context, tmp_path: Path):
    r = beatnote.render(scene, context=context)
    (tmp_path / "file").write_text("")
    with pytest.raises(OSError, match="file"):
        r.write(tmp_path / "file" / "out")


def test_compare_errors(scene, context, tmp_path: Path):
    r = beatnote.render(scene, context=context)
    with pytest.raises(ValueError, match="max_rmse -1 must be ≥ 0"):
        beatnote.compare(r, r, max_rmse=-1)
    with pytest.raises(ValueError, match="no channel `depth`"):
        beatnote.compare(r, r, channel="depth")
    scene.resolution = (6, 4)
    small = beatnote.render(scene, context=context)
    with pytest.raises(ValueError, match="differ in size"):
        beatnote.compare(r, small)
    with pytest.raises(OSError, match="none.exr"):
        beatnote.compare(tmp_path / "none.exr", r)
    with pytest.raises(OSError, match="none.exr"):
        beatnote.read_exr(tmp_path / "none.exr")


def test_spectrum_errors(scene):
    with pytest.raises(ValueError, match="give a reflectance in \\(0, 1\\]"):
        beatnote.spectrum(scene, albedo=2.0)
    with pytest.raises(ValueError, match="no demod offsets"):
        beatnote.suggest_offsets(scene)


def test_arrays_are_read_only(scene, context):
    r = beatnote.render(scene, save_transient=True, context=context)
    for a in (r.Z, r.valid, r.transient, r.transient_origin):
        with pytest.raises(ValueError, match="read-only"):
            a[0, 0] = 1
        with pytest.raises(ValueError):
            a.setflags(write=True)
    edited = r.Z.copy()
    edited[0, 0] = np.nan
    assert not np.isnan(r.Z[0, 0])
