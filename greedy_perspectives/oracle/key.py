"""The oracle cache's key and folder: what an answer on disk is filed under.

The key of a camera's answers (:meth:`~.core.RewardOracle.camera_key`) hashes the drawn
geometry, the camera model, the shader sources, :data:`RENDERER_VERSION` and the text of
:data:`CODE_FILES` (:func:`code_digest`), so no edit of the code that decides an answer can serve
a stale one. The folder is :func:`default_cache_dir` unless a ``cache_dir`` is given.
"""

from __future__ import annotations

import hashlib
import os
from importlib import resources
from importlib.abc import Traversable
from pathlib import Path

__all__ = ["CACHE_ENV", "RENDERER_VERSION", "CODE_FILES", "code_digest", "default_cache_dir"]

CACHE_ENV = "GREEDY_PERSPECTIVES_CACHE"
# Bump when the renderer's output changes without a shader change (part of the cache key).
RENDERER_VERSION = "2"
#: The package's Python sources that decide a density answer (camera matrices, the drawn
#: geometry, CPU culling, what each scissored pass draws, the GL renderer, its targets and
#: readback, the count-to-density step in oracle/core.py and oracle/posed.py, the memo's pose keys
#: and the tables its chunks are loaded into, oracle/tables.py, and rowsets.py, which groups a
#: query's pose sets and the renderer's eye positions): their text is part of the cache key.
#: Any edit of them, comments included, starts a new cache (conservative: a stale answer is worse
#: than a re-render).
CODE_FILES = ("camera.py", "geometry.py", "render/culling.py", "render/draws.py", "render/renderer.py",
              "render/targets.py", "render/reduce.py", "oracle/core.py", "oracle/memo.py", "oracle/posed.py",
              "oracle/tables.py", "rowsets.py")


def _package_root() -> Traversable:
    """The installed package folder (tests point it at a copy)."""
    return resources.files("greedy_perspectives")


def code_digest() -> str:
    """A SHA-256 hex digest of :data:`CODE_FILES` (path, then text, per file): part of the cache key."""
    root = _package_root()
    h = hashlib.sha256()
    for name in CODE_FILES:
        h.update(name.encode())
        h.update(root.joinpath(name).read_bytes())
    return h.hexdigest()


def default_cache_dir() -> Path:
    """``$GREEDY_PERSPECTIVES_CACHE``, else ``$XDG_CACHE_HOME/greedy-perspectives`` or ``~/.cache/...``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "greedy-perspectives"
