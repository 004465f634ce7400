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

import os as _os

# What the CLI's main does first (beatnote_gpu::context::quiet_headless_vulkan), done
# here through os.environ because an imported module cannot know that no other thread
# reads the environment: without a display session, Mesa's device-select layer makes
# libwayland print "XDG_RUNTIME_DIR is invalid"; the layer only reorders adapters, which
# beatnote chooses itself.
if not _os.environ.get("XDG_RUNTIME_DIR") and "NODEVICE_SELECT" not in _os.environ:
    _os.environ["NODEVICE_SELECT"] = "1"

from ._beatnote import (  # noqa: E402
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
