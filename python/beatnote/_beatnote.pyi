"""Type stubs of the compiled module (re-exported by `beatnote`)."""

import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "os.PathLike[str]"]
_Vec3 = Union[Tuple[float, float, float], Sequence[float]]
_F32 = npt.NDArray[np.float32]

class SceneError(ValueError):
    """A scene that is not valid. The message is the scene parser's:
    ``file:line:col: field: what is wrong and the fix``."""

    field: Optional[str]
    """The dotted path the problem is about (``camera.fov_deg``,
    ``mesh[0].albedo``), or None (the file could not be read)."""
    location: Optional[str]
    """``file:line:col`` of the problem, or None."""

class RenderError(RuntimeError):
    """A render, or the GPU device for it, failed; the message says why and what to
    try, as the command line does."""

@final
class Scene:
    """A scene file's TOML document, editable; every edit is validated by the scene
    parser the command line uses (``SceneError`` on failure, the scene unchanged)."""

    @staticmethod
    def load(path: _Path) -> "Scene":
        """Loads a scene file; meshes and the output directory are relative to its
        folder."""
    @staticmethod
    def from_toml(
        text: str, base_dir: Optional[_Path] = None, name: str = "scene.toml"
    ) -> "Scene":
        """A scene from a scene file's text. ``base_dir``: where its relative paths
        start (default: the current directory); ``name``: how messages name the text
        and, through its stem, the default output name."""
    def to_toml(self) -> str:
        """The document: the file as loaded (comments and layout kept) with the edits
        made since."""
    def __getitem__(self, path: str, /) -> Any:
        """The value at a dotted path (``"camera.resolution"``, ``"mesh[0].albedo"``);
        tables are dicts, arrays lists. KeyError where the file sets nothing."""
    def __setitem__(self, path: str, value: Any, /) -> None:
        """Sets a dotted path (missing tables are created, an index one past the end
        appends, None removes the key) and validates the scene."""
    def __delitem__(self, path: str, /) -> None:
        """Removes a dotted path (its default applies again) and validates the scene."""
    def __contains__(self, path: str, /) -> bool: ...
    def update(self, edits: Mapping[str, Any]) -> None:
        """Sets several dotted paths, validated together."""
    def copy(self) -> "Scene":
        """An independent copy."""
    def __copy__(self) -> "Scene": ...
    def __deepcopy__(self, memo: Any) -> "Scene": ...
    @property
    def base_dir(self) -> Path:
        """Where the document's relative paths start (absolute)."""
    @property
    def source(self) -> Optional[Path]:
        """The file the scene was loaded from, as given (None for ``from_toml``)."""
    seed: int
    """``seed``: the seed of every random stream of the render."""
    spp: int
    """``camera.spp``: samples per pixel."""
    resolution: Tuple[int, int]
    """``camera.resolution``: (width, height) in pixels."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    fov_deg: float
    """``camera.fov_deg``: the horizontal field of view, degrees."""
    position_m: _Vec3
    """``camera.position_m``: the camera's position, metres."""
    look_at_m: _Vec3
    """``camera.look_at_m``: the point the camera looks at, metres."""
    up: _Vec3
    """``camera.up``: the camera's up direction."""
    sampling: str
    """``camera.sampling``: ``"center"`` or ``"jittered"``."""
    max_bounces: int
    """``integrator.max_bounces``: the longest path, in reflections."""
    output_name: str
    """``output.name``: the stem of the files ``Render.write`` writes."""
    @property
    def triangles(self) -> int:
        """Triangles loaded from the meshes."""

@final
class Context:
    """A GPU device, kept across renders with the pipelines it built. ``adapter``: an
    index from ``adapters()`` or part of a name (default: $BEATNOTE_ADAPTER, else the
    best present). Renders on one context run one at a time."""

    def __new__(cls, adapter: Union[None, int, str] = None) -> "Context": ...
    @property
    def adapter(self) -> str:
        """The adapter, as ``beatnote adapters`` names it."""

@final
class Render:
    """A render's results: the depth EXR's channels as read-only (height, width)
    arrays, rows top to bottom; frames and transient when asked for."""

    @property
    def Z(self) -> _F32:
        """Planar depth along the camera axis, metres; 0 where not valid."""
    @property
    def Z_truth(self) -> _F32:
        """Planar depth of the pixel-centre ray's first hit, metres; 0 where it misses."""
    @property
    def path_m(self) -> _F32:
        """Unwrapped optical path, metres; 0 where not valid."""
    @property
    def phase_rad(self) -> _F32:
        """Decoded phase with the system phase removed, radians; 0 where not valid."""
    @property
    def amplitude(self) -> _F32:
        """Decoded amplitude, W m^-2 sr^-1."""
    @property
    def valid(self) -> npt.NDArray[np.bool_]:
        """Pixels with a valid return."""
    @property
    def frames(self) -> Union[None, _F32, Tuple[_F32, ...]]:
        """With ``save_frames``: (measurements, frames, height, width), W m^-2 sr^-1 s;
        a tuple of (frames, height, width) arrays when the measurements record
        different numbers of frames."""
    @property
    def frame_target_hz(self) -> List[float]:
        """Each measurement's target frequency, Hz, in the order of ``frames``."""
    @property
    def transient(self) -> Optional[_F32]:
        """With ``save_transient``: (height, width, bins + 1, 2) = (Σw, Σw·(L − L_b))."""
    @property
    def transient_origin(self) -> Optional[npt.NDArray[np.float64]]:
        """With ``save_transient``: each pixel's histogram origin, metres; NaN where
        nothing reached it."""
    @property
    def scene(self) -> Scene:
        """The scene as rendered (overrides applied)."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def attributes(self) -> Dict[str, str]:
        """The depth EXR's header attributes."""
    @property
    def stats(self) -> Dict[str, Any]:
        """``stages``: per stage ``dispatches``, ``host_s``, ``gpu_s``, ``device_mib``;
        and the totals (``seconds``, ``paths``, ``rays``, ``tiles``, ``strategy``, …)."""
    @property
    def stage_table(self) -> str:
        """The stage table ``beatnote render`` prints."""
    @property
    def warnings(self) -> List[str]:
        """What the command line would warn about."""
    def write(self, directory: _Path) -> List[Path]:
        """Writes the files ``beatnote render --out DIRECTORY`` writes, atomically;
        returns their paths."""

@final
class Comparison:
    """``beatnote compare``'s statistics of B − A over one channel."""

    channel: str
    width: int
    height: int
    compared: int
    valid_only_a: int
    valid_only_b: int
    rmse: float
    max_abs: float
    max_abs_at: Optional[Tuple[int, int]]
    p99_abs: float
    mean: float
    mask_mismatch: int
    mask_mismatch_fraction: float
    diff: _F32
    report: str
    violations: List[str]
    passed: Optional[bool]
    """True or False against the tolerances given; None when none was given."""

def render(
    scene: Union[Scene, _Path],
    *,
    spp: Optional[int] = None,
    seed: Optional[int] = None,
    save_frames: bool = False,
    save_transient: bool = False,
    context: Optional[Context] = None,
    tile_pixels: Optional[int] = None,
    progress: Optional[Callable[[float], None]] = None,
) -> Render:
    """Renders a scene as ``beatnote render`` does (``spp``/``seed`` as ``--spp``/
    ``--seed``). Releases the GIL while the GPU works; Ctrl-C stops it after the current
    GPU dispatch (KeyboardInterrupt)."""

def spectrum(
    scene: Union[Scene, _Path], *, albedo: float = 0.5, distance_m: Optional[float] = None
) -> str:
    """The report ``beatnote spectrum`` prints."""

def suggest_offsets(scene: Union[Scene, _Path]) -> List[float]:
    """Demod offsets (Hz, one per emit element) that resolve the scene's beat comb."""

def compare(
    a: Union[Render, _Path],
    b: Union[Render, _Path],
    *,
    channel: str = "Z",
    max_rmse: Optional[float] = None,
    max_abs: Optional[float] = None,
    max_p99: Optional[float] = None,
    max_mask_mismatch: Optional[float] = None,
    diff: Optional[_Path] = None,
    diff_range: Optional[float] = None,
) -> Comparison:
    """Compares B against A (EXR paths or renders) as ``beatnote compare`` does."""

def read_exr(path: _Path) -> Dict[str, _F32]:
    """Every channel of an EXR file as a float32 (height, width) array."""

def read_exr_attributes(path: _Path) -> Dict[str, str]:
    """The text attributes of an EXR file's header."""

def adapters() -> List[str]:
    """The GPU adapters present, as ``beatnote adapters`` lists them."""
