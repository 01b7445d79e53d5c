"""``doctor``: which OpenGL backends work here, the one that would be used, and a render self-test.

:func:`doctor` owns the GL contexts it makes (each released before it returns). With no working
backend it stops after the probe (``selected`` and ``self_test`` are ``None``), and a failure of
the chosen backend is returned as ``error`` after the probe's findings; the self-test
(:func:`greedy_perspectives.bench.self_test`) renders random Split states for ``seconds`` and checks
the planning path against the full-frame reference.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import GreedyPerspectivesError

__all__ = ["DoctorReport", "doctor"]


@dataclass(frozen=True)
class DoctorReport:
    """What ``doctor`` found."""

    backends: tuple[tuple[str, bool, str], ...]  # (backend, works, renderer or failure reason)
    selected: str | None  # "backend: renderer, OpenGL version" of the backend in use, or None
    self_test: dict | None  # greedy_perspectives.bench.self_test's result, or None
    install_hint: str  # what to install when no backend works
    error: GreedyPerspectivesError | None = None  # why the selected backend or the self-test failed
    egl_devices: tuple = ()  # render.context.EGLDevice per device EGL_EXT_device_enumeration lists

    @property
    def any_backend(self) -> bool:
        """True when at least one backend works."""
        return any(ok for _, ok, _ in self.backends)

    @property
    def ok(self) -> bool:
        """True when a backend works and the planning path matched the reference."""
        return self.self_test is not None and bool(self.self_test["matches_reference"])


def doctor(seconds: float = 1.0, backend: str | None = None) -> DoctorReport:
    """Probe every GL backend, make a context with ``backend`` (``None``: ``$GREEDY_PERSPECTIVES_GL``
    or auto) and run the self-test on it for about ``seconds``."""
    from ..bench import self_test
    from ..render.context import INSTALL_HINT, create_context, egl_devices, probe_backends

    backends = tuple(probe_backends())
    devices = tuple(egl_devices())
    if not any(ok for _, ok, _ in backends):
        return DoctorReport(backends, None, None, INSTALL_HINT, egl_devices=devices)
    try:
        gl = create_context(backend)
        try:
            where = f" device {gl.device}" if gl.device is not None else ""
            selected = f"{gl.backend}{where}: {gl.renderer}, OpenGL {gl.version}"
        finally:
            gl.release()
        return DoctorReport(backends, selected, self_test(seconds, backend=backend), INSTALL_HINT,
                            egl_devices=devices)
    except GreedyPerspectivesError as exc:  # e.g. a backend forced with --gl that does not work here
        return DoctorReport(backends, None, None, INSTALL_HINT, error=exc, egl_devices=devices)
