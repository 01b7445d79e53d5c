"""Headless OpenGL rendering: context creation, culling, the face-pixel counter, images.

The package's only GL code. :class:`Renderer` owns one context and all its objects; see
:mod:`.renderer` for the two counting paths and :mod:`.context` for the backends.
"""

from .context import GLContext, create_context, probe_backends
from .image import encode_png, write_png
from .renderer import Renderer

__all__ = ["GLContext", "Renderer", "create_context", "encode_png", "probe_backends", "write_png"]
