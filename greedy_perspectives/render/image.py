"""Old home of the PNG writer: re-exports :mod:`.png` (import from there)."""

from .png import encode_png, write_png

__all__ = ["write_png", "encode_png"]
