"""Off-screen OpenGL for pyrender: OSMesa (software, no display, no GPU), with EGL as the automatic fallback.

PyOpenGL binds its platform when it is first imported, so the choice is made before that, from what the system
has: OSMesa when its library offers ``OSMesaCreateContextAttribs`` (the OpenGL 3.3 core context pyrender needs;
Debian ``libosmesa6``), else EGL (Debian ``libegl1`` with ``libegl-mesa0``, or a GPU driver). A platform the user
set in ``PYOPENGL_PLATFORM`` is respected.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

PLATFORM_VARIABLE = "PYOPENGL_PLATFORM"


class OffscreenUnavailable(RuntimeError):
    """No off-screen OpenGL platform could be set up (a missing system library, not bad input)."""


def _has_symbol(library: str | None, symbol: str) -> bool:
    if not library:
        return False
    try:
        return hasattr(ctypes.CDLL(library), symbol)
    except OSError:
        return False


def choose_platform(find_library=ctypes.util.find_library, has_symbol=_has_symbol) -> str:
    """'osmesa' or 'egl' for this system (``PYOPENGL_PLATFORM`` wins when set); raises OffscreenUnavailable."""
    chosen = os.environ.get(PLATFORM_VARIABLE)
    if chosen:
        return chosen
    if has_symbol(find_library("OSMesa"), "OSMesaCreateContextAttribs"):
        return "osmesa"
    if has_symbol(find_library("EGL"), "eglGetDisplay"):
        return "egl"
    raise OffscreenUnavailable(
        "no off-screen OpenGL found: install OSMesa (Debian: apt-get install libosmesa6) or EGL "
        "(apt-get install libegl1 libegl-mesa0), or set PYOPENGL_PLATFORM"
    )


def import_pyrender():
    """Import pyrender on the chosen off-screen platform and return the module."""
    if "OpenGL" not in sys.modules:
        os.environ[PLATFORM_VARIABLE] = choose_platform()
    elif not os.environ.get(PLATFORM_VARIABLE):
        raise OffscreenUnavailable(
            "OpenGL was imported before the renderer chose an off-screen platform: "
            "set PYOPENGL_PLATFORM=osmesa (or egl)"
        )
    try:
        import pyrender
    except ImportError as exc:
        raise OffscreenUnavailable(f"pyrender cannot be imported ({exc}): reinstall shoulder-fmu") from None
    return pyrender


def _context_free_program_cache(pyrender):
    """pyrender keys its shader cache by the current context handle, and OSMesa's handles compare unequal from one
    call to the next: every draw then recompiled (and leaked) its shader program. A renderer owns one context,
    so its cache needs no context in the key."""

    class ContextFreeProgramCache(pyrender.shader_program.ShaderProgramCache):
        def __init__(self):
            super().__init__()
            self._programs = {}

        def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
            key = (vertex_shader, fragment_shader, geometry_shader, tuple(sorted((defines or {}).items())))
            if key not in self._programs:
                self._programs[key] = super().get_program(vertex_shader, fragment_shader, geometry_shader, defines)
            return self._programs[key]

        def clear(self):
            super().clear()
            self._programs = {}

    return ContextFreeProgramCache()


def offscreen_renderer(width: int, height: int):
    """A pyrender.OffscreenRenderer of the given size on the chosen platform."""
    pyrender = import_pyrender()
    try:
        renderer = pyrender.OffscreenRenderer(width, height)
    except Exception as exc:  # the platform's own errors (OSMesa/EGL context creation) have no common base
        raise OffscreenUnavailable(
            f"cannot create a {os.environ.get(PLATFORM_VARIABLE)} OpenGL context ({exc.__class__.__name__}: {exc})"
        ) from None
    renderer._renderer._program_cache = _context_free_program_cache(pyrender)
    return renderer
