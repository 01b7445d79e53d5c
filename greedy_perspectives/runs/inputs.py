"""Validating the options of a run request: start configurations, scenario names, view indices.

Every check raises :class:`InputError`, a one-line :class:`~greedy_perspectives.errors.GreedyPerspectivesError`
that names the offending argument in :attr:`InputError.param` (the API parameter: ``starts``,
``only``, ``robot``, ...), so a front end can point at its own option (the CLI maps ``starts`` to
``--start``) and exit 2 without a traceback.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..errors import GreedyPerspectivesError

__all__ = ["InputError", "parse_starts", "check_index", "check_scale", "check_distinct"]


class InputError(GreedyPerspectivesError, ValueError):
    """A bad argument of a run request. ``param``: the API parameter at fault, or ``None`` when the
    request as a whole cannot be run (e.g. the formation on a scenario without a formation section)."""

    def __init__(self, message: str, param: str | None = None):
        super().__init__(message)
        self.param = param


def parse_starts(text: str | Sequence[int], n_starts: int) -> list[int]:
    """``all``, ``3``, ``0-2`` or ``0,4,7`` (or a sequence of ints) -> start configuration indices
    in ``0..n_starts-1``, in the given order, duplicates dropped (the first occurrence kept). A
    range is checked against the bounds before it is expanded (``0-2000000000`` is one error)."""
    if not isinstance(text, str):
        out = [int(k) for k in text]
        shown = ",".join(str(k) for k in out)
    else:
        shown = text = text.strip().lower()
        if text == "all":
            return list(range(n_starts))
        out = []
        try:
            for part in text.split(","):
                if "-" in part:
                    a, b = (int(v) for v in part.split("-", 1))
                    if not 0 <= a <= b < n_starts:
                        raise InputError(f"start configurations are 0..{n_starts - 1}; got {text!r}", "starts")
                    out.extend(range(a, b + 1))
                else:
                    out.append(int(part))
        except InputError:
            raise
        except ValueError:
            raise InputError(f"expected 'all', K, K-L or K,L,...; got {text!r}", "starts") from None
    bad = [k for k in out if not 0 <= k < n_starts]
    if bad or not out:
        raise InputError(f"start configurations are 0..{n_starts - 1}; got {shown!r}", "starts")
    return list(dict.fromkeys(out))


def check_scale(scale: float, size: tuple[int, int], limit: int) -> tuple[int, int]:
    """The image size ``size`` (px) times ``scale``: ``scale`` finite and > 0, each side 1..``limit`` px."""
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be a finite number > 0, got {scale:g}", "scale")
    w, h = round(size[0] * scale), round(size[1] * scale)
    if min(w, h) < 1 or max(w, h) > limit:
        hi = limit / max(size)
        raise InputError(f"scale {scale:g} gives {w} x {h} px; each side must be 1..{limit} px "
                         f"(MAX_RENDER_SIDE), so scale must be in {1 / min(size):.3g}..{hi:.3g}", "scale")
    return (w, h)


def check_distinct(names: Sequence[str], specs: Sequence[str]) -> None:
    """No two scenarios of one request with one name (their runs would be the same files)."""
    seen: dict[str, str] = {}
    for n, s in zip(names, specs):
        if n in seen:
            raise InputError(f"scenario {n!r} is given twice ({seen[n]} and {s}); its runs would overwrite "
                             f"each other", "scenarios")
        seen[n] = s


def check_index(value: int, n: int, name: str) -> int:
    """``value`` if it is in ``0..n-1``, else an :class:`InputError` ``"<name> must be in 0..<n-1>"``."""
    if not 0 <= value < n:
        raise InputError(f"{name} must be in 0..{n - 1}", name)
    return value
