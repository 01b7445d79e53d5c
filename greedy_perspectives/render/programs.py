"""The GLSL sources of the renderer and their digest.

The shaders are files in ``shaders/`` (shipped as the ``greedy_perspectives.shaders`` package
data). :func:`shader_source` reads one, optionally with ``#define`` lines inserted right after its
``#version`` line (the colour variants of the map and actor programs use ``COLOR``).
:func:`shader_digest` is a SHA-256 over the names and plain sources of :data:`SHADER_FILES`, in
that order; it is part of the oracle's cache key, so any shader edit invalidates cached answers.
"""

from __future__ import annotations

import hashlib
from importlib import resources

__all__ = ["SHADER_FILES", "shader_source", "shader_digest"]

#: Every shader file of the renderer, in digest order.
SHADER_FILES = ("map.vert", "map.geom", "actor.vert", "id.frag", "color.frag", "count.comp")


def shader_source(name: str, defines: tuple[str, ...] = ()) -> str:
    """The GLSL source of ``shaders/<name>``, with ``#define`` lines inserted after ``#version``."""
    text = resources.files("greedy_perspectives.shaders").joinpath(name).read_text()
    if not defines:
        return text
    first, rest = text.split("\n", 1)
    return first + "\n" + "".join(f"#define {d}\n" for d in defines) + rest


def shader_digest() -> str:
    """A SHA-256 hex digest of every shader source (name, then text, per file): part of the
    oracle's cache key."""
    h = hashlib.sha256()
    for name in SHADER_FILES:
        h.update(name.encode())
        h.update(shader_source(name).encode())
    return h.hexdigest()
