"""beatnote: a GPU path-traced time-of-flight renderer, as a Python module.

Scenes are the renderer's TOML scene files, held as editable objects
(:class:`Scene`); :func:`render` renders one on the GPU and returns its depth,
phase, amplitude and validity as numpy arrays (:class:`Render`), the same values
the command line writes to its EXR. See docs/python.md in the repository.

    >>> import beatnote
    >>> scene = beatnote.Scene.load("scenes/plane/scene.toml")
    >>> scene.resolution = (64, 48)
    >>> r = beatnote.render(scene, seed=1)
    >>> r.Z.shape, r.Z.dtype
    ((48, 64), dtype('float32'))
"""

from ._beatnote import (
    Comparison,
    Context,
    Render,
    RenderError,
    Scene,
    SceneError,
    __version__,
    adapters,
    compare,
    read_exr,
    read_exr_attributes,
    render,
    spectrum,
    suggest_offsets,
)

__all__ = [
    "Comparison",
    "Context",
    "Render",
    "RenderError",
    "Scene",
    "SceneError",
    "__version__",
    "adapters",
    "compare",
    "read_exr",
    "read_exr_attributes",
    "render",
    "spectrum",
    "suggest_offsets",
]
