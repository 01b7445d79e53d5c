"""The reward oracle: per-face pixel densities of the actors for camera views.

- :mod:`.protocol`: :class:`DensityOracle`, the one interface planners use (also implemented by
  :class:`greedy_perspectives.client.OracleClient`), and :class:`OracleStats`;
- :mod:`.core`: :class:`RewardOracle`, rendering in process with memo tables and a disk cache;
- :mod:`.store`: :class:`ChunkStore`, the on-disk chunk files (atomic writes, checksums,
  corruption handling, compaction).

The reward maths is :mod:`greedy_perspectives.rewards`; :func:`view_reward` and
:func:`marginal_gain` are re-exported here for old imports.
"""

from ..rewards import marginal_gain, view_reward
from .core import RewardOracle
from .key import CACHE_ENV, RENDERER_VERSION, default_cache_dir
from .memo import _pose_key, _StateTable
from .protocol import INSIDE_MODES, DensityOracle, OracleStats
from .store import COMPACT_AT, MAGIC, ChunkStore, read_chunk

# old private spellings (oracle.py), kept while importers move
_read_chunk = read_chunk
_MAGIC = MAGIC
_COMPACT_AT = COMPACT_AT

__all__ = ["RewardOracle", "DensityOracle", "OracleStats", "ChunkStore", "view_reward", "marginal_gain",
           "default_cache_dir", "read_chunk", "MAGIC", "COMPACT_AT", "CACHE_ENV", "INSIDE_MODES", "RENDERER_VERSION",
           "_read_chunk", "_MAGIC", "_COMPACT_AT", "_StateTable", "_pose_key"]
