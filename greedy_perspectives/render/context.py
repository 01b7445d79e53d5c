"""OpenGL context creation without a display or a GPU: EGL, then OSMesa, then a hidden glfw window.

``GREEDY_PERSPECTIVES_GL=egl|osmesa|glfw|auto`` (or the CLI's ``--gl``) forces one backend.
``egl:N`` (or ``GREEDY_PERSPECTIVES_GL_DEVICE=N``, which implies ``egl``) picks EGL device ``N`` of
those ``EGL_EXT_device_enumeration`` lists (glcontext's ``device_index``; default 0): on a machine
with Mesa and an NVIDIA driver both the GPU and Mesa's software device are listed, and
:func:`egl_devices` (``doctor``) says which index is which. An index out of range is an error that
names the device count, never a silent fall-back to another backend.
Before the first context, ``EGL_PLATFORM=surfaceless`` (so EGL needs no display) and
``LP_NUM_THREADS=0`` (llvmpipe rasterises on the calling thread: measured 2.6x faster for the
small scissored draws of the planning path, see ``../shared/RENDERING-SPEED.md``) are set unless
the environment already sets them. Use two processes, not llvmpipe threads, to use two cores.

A new context is left current. A :class:`GLContext` reads the driver's strings (``GL_RENDERER``,
``GL_VERSION``) once, with its own context current, right when it is made: moderngl caches
``Context.info`` on the first read and answers it from whichever context is current at that
moment (an empty string if none is).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import moderngl

from ..errors import GLUnavailableError

__all__ = ["GLContext", "EGLDevice", "create_context", "probe_backends", "egl_devices", "egl_device_count",
           "parse_backend", "BACKENDS", "REQUIRED_GL", "INSTALL_HINT"]

BACKENDS = ("egl", "osmesa", "glfw")
REQUIRED_GL = 330  # geometry shaders, integer render targets; compute needs 430 and is optional
INSTALL_HINT = ("install Mesa's EGL and software rasteriser: apt-get install libegl1 libegl-mesa0 libgl1 "
                "libgl1-mesa-dri (optionally libosmesa6 for the OSMesa fallback)")
ENV_VAR = "GREEDY_PERSPECTIVES_GL"
DEVICE_ENV_VAR = "GREEDY_PERSPECTIVES_GL_DEVICE"


@dataclass
class GLContext:
    """A live moderngl context and how it was made; ``release()`` frees it and its backend."""

    ctx: moderngl.Context
    backend: str
    _release: Callable[[], None] = field(default=lambda: None, repr=False)
    device: int | None = None  # the EGL device index asked for (``egl:N``), None for the default

    def __post_init__(self) -> None:
        # every maker returns with its context current: fill moderngl's cache of ctx.info from it
        # now (module docstring), and leave it current for the caller's set-up
        self.ctx.info  # noqa: B018 - read for its side effect

    @property
    def renderer(self) -> str:
        """The driver's ``GL_RENDERER`` string, e.g. ``llvmpipe (LLVM 15.0.6, 256 bits)``."""
        return str(self.ctx.info.get("GL_RENDERER", "?"))

    @property
    def version(self) -> str:
        """The driver's ``GL_VERSION`` string, e.g. ``4.5 (Core Profile) Mesa 22.3.6``."""
        return str(self.ctx.info.get("GL_VERSION", "?"))

    def release(self) -> None:
        """Release the moderngl context, then the backend's own handles; safe to call twice."""
        try:
            self.ctx.release()
        finally:
            self._release()
            self._release = lambda: None


def _prepare_environment() -> None:
    """Surfaceless EGL and single-threaded llvmpipe unless the environment says otherwise."""
    os.environ.setdefault("EGL_PLATFORM", "surfaceless")
    os.environ.setdefault("LP_NUM_THREADS", "0")


def _egl(device: int | None = None) -> GLContext:
    """A standalone EGL context (surfaceless: no display, no window), on EGL device ``device``
    (glcontext's ``device_index``) when given."""
    settings: dict[str, Any] = {"backend": "egl"}  # moderngl's stub types **settings too narrowly
    if device is not None:
        settings["device_index"] = device
    ctx = moderngl.create_context(standalone=True, require=REQUIRED_GL, **settings)
    return GLContext(ctx, "egl", device=device)


_EGL_EXTENSIONS, _EGL_VENDOR, _EGL_DRM_DEVICE_FILE_EXT = 0x3055, 0x3053, 0x3233


def _egl_device_api() -> tuple[Callable[..., int], Callable[..., bytes | None]] | None:
    """libEGL's ``eglQueryDevicesEXT`` and ``eglQueryDeviceStringEXT``, or None where libEGL or
    ``EGL_EXT_device_enumeration`` is missing."""
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        lib = ctypes.CDLL(name)
    except OSError:
        return None
    lib.eglQueryString.restype = ctypes.c_char_p
    lib.eglQueryString.argtypes = [ctypes.c_void_p, ctypes.c_int]
    client = lib.eglQueryString(None, _EGL_EXTENSIONS) or b""
    if b"EGL_EXT_device_enumeration" not in client.split() and b"EGL_EXT_device_base" not in client.split():
        return None
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query = lib.eglGetProcAddress(b"eglQueryDevicesEXT")
    if not query:
        return None
    devices = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                               ctypes.POINTER(ctypes.c_int))(query)
    text_addr = lib.eglGetProcAddress(b"eglQueryDeviceStringEXT")
    text = (ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(text_addr) if text_addr
            else (lambda _device, _name: None))
    return devices, text


def _egl_device_handles() -> list[tuple[int, str]] | None:
    """``(handle, DRM device file or '')`` per EGL device, in glcontext's index order; None where
    EGL cannot enumerate devices."""
    api = _egl_device_api()
    if api is None:
        return None
    query, text = api
    n = ctypes.c_int(0)
    if not query(0, None, ctypes.byref(n)):
        return None
    handles = (ctypes.c_void_p * max(n.value, 1))()
    if not query(n.value, handles, ctypes.byref(n)):
        return None
    out = []
    for i in range(n.value):
        exts = (text(handles[i], _EGL_EXTENSIONS) or b"").split()
        drm = text(handles[i], _EGL_DRM_DEVICE_FILE_EXT) if b"EGL_EXT_device_drm" in exts else None
        out.append((int(handles[i] or 0), (drm or b"").decode(errors="replace")))
    return out


def egl_device_count() -> int | None:
    """How many devices ``EGL_EXT_device_enumeration`` lists, None where it is unavailable."""
    handles = _egl_device_handles()
    return None if handles is None else len(handles)


@dataclass(frozen=True)
class EGLDevice:
    """One EGL device: its index for ``--gl egl:N``, whether a context could be made on it, and
    the driver's strings (or the failure) read from that context."""

    index: int
    works: bool
    renderer: str  # GL_RENDERER, or why no context could be made
    vendor: str = ""  # GL_VENDOR
    version: str = ""  # GL_VERSION
    drm_file: str = ""  # EGL_DRM_DEVICE_FILE_EXT where the device has one (hardware devices)

    @property
    def software(self) -> bool:
        """True for Mesa's software rasterisers (llvmpipe, softpipe, lavapipe)."""
        return any(w in self.renderer.lower() for w in ("llvmpipe", "softpipe", "software"))

    def as_dict(self) -> dict[str, Any]:
        """The device as JSON-ready fields."""
        return {"index": self.index, "works": self.works, "renderer": self.renderer, "vendor": self.vendor,
                "version": self.version, "drm_file": self.drm_file, "software": self.software}


def egl_devices() -> list[EGLDevice]:
    """Every EGL device, with a context made (and released) on each to read its strings; empty
    where EGL cannot enumerate devices."""
    _prepare_environment()
    handles = _egl_device_handles()
    out = []
    for i, (_handle, drm) in enumerate(handles or []):
        try:
            gl = _egl(i)
        except Exception as exc:
            out.append(EGLDevice(i, False, _reason(exc), drm_file=drm))
            continue
        try:
            out.append(EGLDevice(i, True, gl.renderer, str(gl.ctx.info.get("GL_VENDOR", "?")), gl.version, drm))
        finally:
            gl.release()
    return out


# OSMesa constants (GL/osmesa.h)
_OSMESA_FORMAT, _OSMESA_DEPTH_BITS, _OSMESA_STENCIL_BITS, _OSMESA_ACCUM_BITS = 0x22, 0x30, 0x31, 0x32
_OSMESA_PROFILE, _OSMESA_CORE_PROFILE = 0x33, 0x34
_OSMESA_CONTEXT_MAJOR_VERSION, _OSMESA_CONTEXT_MINOR_VERSION = 0x36, 0x37
_GL_RGBA, _GL_UNSIGNED_BYTE = 0x1908, 0x1401


class _ProcLoader:
    """A moderngl loader object over a ``get_proc_address(name)`` function."""

    def __init__(self, proc: Callable[[bytes], int], make_current: Callable[[], None]) -> None:
        self._proc = proc
        self._make_current = make_current

    def load_opengl_function(self, name: str) -> int:
        """The address of GL function ``name``, 0 if the backend has none."""
        return self._proc(name.encode()) or 0

    def __enter__(self) -> None:
        self._make_current()

    def __exit__(self, *args: object) -> None:
        pass

    def release(self) -> None:
        """Nothing to free here: :meth:`GLContext.release` frees the backend's handles."""


def _context_from_loader(loader: _ProcLoader) -> moderngl.Context:
    """A moderngl context over the GL functions ``loader`` finds; refuses one below OpenGL 3.3."""
    moderngl.init_context(loader)
    ctx = moderngl.get_context()
    if ctx.version_code < REQUIRED_GL:
        raise RuntimeError(f"OpenGL {ctx.version_code} < required {REQUIRED_GL}")
    return ctx


def _address(pointer: int | ctypes.c_void_p | None) -> int:
    """A function address from a ctypes ``c_void_p`` result (an int, ``None`` or a ``c_void_p``)."""
    if isinstance(pointer, ctypes.c_void_p):
        return pointer.value or 0
    return int(pointer or 0)


def _osmesa() -> GLContext:
    """An OSMesa context with a 4 x 4 default framebuffer (a 4.5, else a 3.3 core profile)."""
    name = ctypes.util.find_library("OSMesa")
    if name is None:
        raise RuntimeError("libOSMesa not found (Debian: libosmesa6; Mesa >= 25.1 no longer ships it)")
    lib = ctypes.CDLL(name)
    lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
    lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
    lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
    lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
    lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
    lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
    attribs = (ctypes.c_int * 15)(
        _OSMESA_FORMAT, _GL_RGBA, _OSMESA_DEPTH_BITS, 24, _OSMESA_STENCIL_BITS, 0, _OSMESA_ACCUM_BITS, 0,
        _OSMESA_PROFILE, _OSMESA_CORE_PROFILE, _OSMESA_CONTEXT_MAJOR_VERSION, 4,
        _OSMESA_CONTEXT_MINOR_VERSION, 5, 0)
    handle = lib.OSMesaCreateContextAttribs(attribs, None)
    if not handle:
        attribs[11], attribs[13] = 3, 3  # try a 3.3 core profile
        handle = lib.OSMesaCreateContextAttribs(attribs, None)
    if not handle:
        raise RuntimeError("OSMesaCreateContextAttribs failed for a 4.5 and a 3.3 core profile")
    buf = (ctypes.c_ubyte * (4 * 4 * 4))()  # a 4 x 4 default framebuffer; we render to FBOs

    def make_current() -> None:
        if not lib.OSMesaMakeCurrent(handle, buf, _GL_UNSIGNED_BYTE, 4, 4):
            raise RuntimeError("OSMesaMakeCurrent failed")

    make_current()
    ctx = _context_from_loader(_ProcLoader(lambda n: lib.OSMesaGetProcAddress(n), make_current))
    ctx.extra = buf  # keep the default framebuffer's memory alive with the context
    return GLContext(ctx, "osmesa", lambda: lib.OSMesaDestroyContext(handle))


def _glfw() -> GLContext:
    """A hidden 16 x 16 glfw window's OpenGL 3.3 core context (needs a display)."""
    import glfw

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError("no display (DISPLAY / WAYLAND_DISPLAY unset)")
    if not glfw.init():
        raise RuntimeError("glfw.init() failed")
    glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
    glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
    glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
    glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
    window = glfw.create_window(16, 16, "greedy-perspectives", None, None)
    if not window:
        glfw.terminate()
        raise RuntimeError("glfw could not create a hidden OpenGL 3.3 window")
    glfw.make_context_current(window)
    ctx = _context_from_loader(_ProcLoader(lambda n: _address(glfw.get_proc_address(n.decode())),
                                           lambda: glfw.make_context_current(window)))

    def release() -> None:
        glfw.destroy_window(window)
        glfw.terminate()

    return GLContext(ctx, "glfw", release)


_MAKERS: dict[str, Callable[[], GLContext]] = {"egl": _egl, "osmesa": _osmesa, "glfw": _glfw}


def _reason(exc: BaseException) -> str:
    """``Type: first line of the message``, for one-line failure reports."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".strip().rstrip(":")


def parse_backend(text: str) -> tuple[str, int | None]:
    """``(backend, EGL device index or None)`` from ``auto``, ``egl``, ``egl:N``, ``osmesa`` or
    ``glfw`` (case and spaces forgiven); raises ``ValueError`` naming the choices otherwise."""
    choice = text.strip().lower()
    name, sep, index = choice.partition(":")
    if name == "egl" and sep:
        if not index.strip().isdigit():
            raise ValueError(f"bad EGL device in {text!r}: expected egl:N with N a device index >= 0")
        return "egl", int(index)
    if name in ("auto", *BACKENDS) and not sep:
        return name, None
    raise ValueError(f"unknown OpenGL backend {choice!r}; expected one of auto, {', '.join(BACKENDS)} or egl:N")


def _device_from_env() -> int | None:
    text = os.environ.get(DEVICE_ENV_VAR, "").strip()
    if not text:
        return None
    if not text.isdigit():
        raise GLUnavailableError(f"{DEVICE_ENV_VAR}={text!r}: expected an EGL device index >= 0")
    return int(text)


def _check_device(device: int, source: str) -> None:
    """Raise :class:`GLUnavailableError` naming the device count when ``device`` is not listed."""
    n = egl_device_count()
    if n is None:
        raise GLUnavailableError(f"EGL device {device} requested ({source}) but EGL here cannot list devices "
                                 "(no libEGL with EGL_EXT_device_enumeration)")
    if device >= n:
        raise GLUnavailableError(
            f"EGL device {device} requested ({source}) but EGL lists {n} device{'s' if n != 1 else ''}"
            f" (valid: {('0' if n == 1 else f'0..{n - 1}') if n else 'none'}); `greedy-perspectives doctor` lists them")


def create_context(backend: str | None = None) -> GLContext:
    """A new OpenGL context from ``backend`` (default: ``$GREEDY_PERSPECTIVES_GL`` or ``auto``).

    ``auto`` tries EGL, OSMesa and glfw in that order. ``egl:N`` (or ``$GREEDY_PERSPECTIVES_GL_DEVICE``
    with ``egl`` or ``auto``) uses EGL device ``N`` only. Raises :class:`GLUnavailableError` listing
    every attempt, why it failed, and the packages to install, or naming the device count when
    ``N`` is out of range.
    """
    _prepare_environment()
    source = "--gl" if backend else ENV_VAR
    try:
        choice, device = parse_backend(backend or os.environ.get(ENV_VAR) or "auto")
    except ValueError as exc:
        raise GLUnavailableError(f"{exc} (from {source})") from None
    if device is None:
        device = _device_from_env()
        source = f"{DEVICE_ENV_VAR}={device}"
        if device is not None and choice not in ("auto", "egl"):
            raise GLUnavailableError(f"{DEVICE_ENV_VAR} selects an EGL device, but the backend is {choice!r}")
    else:
        source = f"{'--gl' if backend else ENV_VAR} egl:{device}"
    if device is not None:
        _check_device(device, source)
        choice = "egl"
    if choice == "auto":
        order = list(BACKENDS)
    else:
        order = [choice]
    failures = []
    for name in order:
        try:
            return _egl(device) if name == "egl" else _MAKERS[name]()
        except Exception as exc:  # every backend fails in its own way; report them all
            failures.append(f"{name}: {_reason(exc)}")
    raise GLUnavailableError("no OpenGL backend works here; tried " + "; ".join(failures) + f". To fix: {INSTALL_HINT}")


def probe_backends() -> list[tuple[str, bool, str]]:
    """``(backend, works, renderer or failure reason)`` for every backend, for ``doctor``."""
    out = []
    for name in BACKENDS:
        _prepare_environment()
        try:
            gl = _MAKERS[name]()
        except Exception as exc:
            out.append((name, False, _reason(exc)))
            continue
        try:
            out.append((name, True, f"{gl.renderer}, OpenGL {gl.version}"))
        finally:
            gl.release()
    return out
