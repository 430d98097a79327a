"""The standalone OpenGL 4.1+ context (EGL on Linux), with an error that says what to install."""
from __future__ import annotations

import sys

from ..core.errors import RenderError

GL_REQUIRE = 410


def create_context(device_index: int = 0):
    """A headless moderngl context on EGL device `device_index` (Linux: the GPU to use, where a machine
    has several); raises RenderError naming what is missing."""
    try:
        import moderngl
    except ImportError as e:
        raise RenderError(f"moderngl is not importable ({e}): in Blender, install the extension's zip for this "
                          f"platform; from the source tree, run `make venv`") from None
    kwargs = {"standalone": True, "require": GL_REQUIRE}
    if sys.platform.startswith("linux"):
        kwargs["backend"] = "egl"
        if device_index:
            kwargs["device_index"] = int(device_index)
    try:
        return moderngl.create_context(**kwargs)
    except Exception as e:  # glcontext raises plain Exceptions with the loader's message
        hint = ("install an EGL driver: a GPU driver, or Mesa's software one "
                "(Debian/Ubuntu: apt install libegl1 libgl1-mesa-dri)") if sys.platform.startswith("linux") \
            else "update the graphics driver (OpenGL 4.1 or later is needed)"
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise RenderError(f"no OpenGL {GL_REQUIRE // 100}.{GL_REQUIRE % 100 // 10} context could be created "
                          f"({msg}); {hint}") from None


_GL_FINISH = None


def _gl_finish_function():
    """glFinish through ctypes, which lets go of Python's GIL while the call waits: moderngl's own
    finish() holds it, so a thread waiting for the GPU (on llvmpipe: for the CPU cores to finish
    the frame) would stop every other Python thread, Blender's interface included. None where the
    GL library cannot be found (then moderngl's finish is used)."""
    global _GL_FINISH
    if _GL_FINISH is None:
        import ctypes
        import ctypes.util
        fn = False
        names = {"linux": ("libGL.so.1", "libOpenGL.so.0", "libGL.so"), "win32": ("opengl32",),
                 "darwin": ("/System/Library/Frameworks/OpenGL.framework/OpenGL",)}
        for name in next((v for k, v in names.items() if sys.platform.startswith(k)), ()):
            try:
                lib = ctypes.CDLL(ctypes.util.find_library(name) or name)
                fn = lib.glFinish
                fn.restype, fn.argtypes = None, []
                break
            except (OSError, AttributeError):
                continue
        _GL_FINISH = fn
    return _GL_FINISH or None


def gl_finish(ctx) -> None:
    """Wait for the context's work to finish without holding the GIL (the context is current)."""
    fn = _gl_finish_function()
    if fn is None:
        ctx.finish()
    else:
        fn()


def renderer_string(ctx) -> str:
    info = ctx.info
    return f"{info.get('GL_RENDERER', '?')} ({info.get('GL_VERSION', '?')})"


SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swiftshader", "swrast")


def is_software(renderer: str) -> bool:
    """A CPU rasteriser (Mesa's llvmpipe and kin), not a GPU."""
    r = renderer.lower()
    return any(name in r for name in SOFTWARE_RENDERERS)
