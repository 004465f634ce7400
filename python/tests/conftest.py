"""Shared fixtures: a tiny scene (a few hundred paths render in well under a second on
lavapipe) and the `beatnote` command line, which the module's results are checked
against."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

import beatnote

REPO = Path(__file__).resolve().parents[2]

# A plane tilted 25° two metres in front of a two-frequency homodyne camera, with shot
# noise: pixel jitter and noise both draw from the seed's streams.
TINY_SCENE = """\
# The Python tests' scene: small enough for lavapipe on two cores.
version = 1
seed = 3

[camera]
position_m = [0.0, 0.0, 0.0]
look_at_m = [0.0, 0.0, -1.0]
up = [0.0, 1.0, 0.0]
fov_deg = 50.0         # horizontal
resolution = [12, 8]
spp = 2
sampling = "jittered"

[[light]]
type = "point"
power_w = 1.0          # at the camera

[[mesh]]
file = "plane.obj"
albedo = 0.5
translation_m = [0.0, 0.0, -2.0]
rotation_deg = [25.0, 0.0, 0.0]

[film]
bin_width_opl_m = 1e-2
temporal_bins = 16
origin = "first_hit"

[sensor]
type = "homodyne"
waveform = "sine"
frequencies_hz = [30e6, 40e6]
phase_steps_deg = [0, 90, 180, 270]
exposure_s = 0.025

[sensor.photon]
pixel_pitch_m = 10e-6
f_number = 2.0

[sensor.noise]
shot = true

[output]
directory = "out"
name = "tiny"
"""


@pytest.fixture
def scene_dir(tmp_path: Path) -> Path:
    """A folder with the tiny scene (`tiny.toml`) and its mesh."""
    shutil.copy(REPO / "scenes" / "plane" / "plane.obj", tmp_path / "plane.obj")
    (tmp_path / "tiny.toml").write_text(TINY_SCENE)
    return tmp_path


@pytest.fixture
def scene_path(scene_dir: Path) -> Path:
    return scene_dir / "tiny.toml"


@pytest.fixture
def scene(scene_path: Path) -> beatnote.Scene:
    return beatnote.Scene.load(scene_path)


@pytest.fixture(scope="session")
def context() -> beatnote.Context:
    """One device for the whole session (it keeps the pipelines it builds)."""
    return beatnote.Context()


def cli_path() -> Path:
    """The `beatnote` binary: $BEATNOTE_CLI, else this checkout's release or debug build."""
    if "BEATNOTE_CLI" in os.environ:
        candidates = [Path(os.environ["BEATNOTE_CLI"])]
    else:
        candidates = [REPO / "target" / profile / "beatnote" for profile in ("release", "debug")]
    for path in candidates:
        if path.is_file():
            return path
    pytest.fail(
        f"the beatnote command line is not at {' or '.join(map(str, candidates))}: build it "
        "with `cargo build --release -p beatnote-cli` or set BEATNOTE_CLI"
    )


@pytest.fixture(scope="session")
def cli():
    """Runs `beatnote ARGS...`; fails the test with its output when it fails."""
    path = cli_path()

    def run(*args: object) -> subprocess.CompletedProcess:
        done = subprocess.run(
            [str(path), *map(str, args)], capture_output=True, text=True, timeout=300
        )
        if done.returncode != 0:
            pytest.fail(f"beatnote {' '.join(map(str, args))} failed:\n{done.stderr}")
        return done

    return run
