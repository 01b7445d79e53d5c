"""Benchmarks (``make bench``, ``greedy-perspectives bench ...``) and the doctor's self-test.

Numbers are ratios measured in one run, the compared variants interleaved round by round, because
the machines are shared and noisy; absolute rates are reported beside them for the record. Every
benchmark returns a JSON-ready ``dict``; its keys are part of the interface (``bench.json``).

- :func:`bench_render` (:mod:`.render`): the planning path against the naive full-frame path;
- :func:`bench_plan` (:mod:`.plan`): planning with a cold and with warm oracle caches;
- :func:`bench_altitude` (:mod:`.altitude`): three altitude levels against one, cold;
- :func:`bench_service` (:mod:`.service`): the HTTP service against the in-process oracle;
- :func:`bench_replan` (:mod:`.replan`): receding-horizon replan latency, cold cache;
- :func:`~.executors.bench_executors` (:mod:`.executors`): a sweep with 1 and 2 workers, local and
  Ray (``bench executors``, the table of docs/scaling.md; not part of ``bench all``: minutes);
- :func:`self_test` (:mod:`.selftest`): ``doctor``'s throughput and exactness check;
- :func:`machine_info` (:mod:`.common`): what the numbers were measured on.
"""

from __future__ import annotations

from .altitude import bench_altitude
from .common import machine_info
from .plan import AUTHORS_SPLIT_SECONDS, AUTHORS_SPLIT_SOURCE, bench_plan
from .render import bench_render
from .replan import bench_replan
from .selftest import self_test
from .service import bench_service

__all__ = ["AUTHORS_SPLIT_SECONDS", "AUTHORS_SPLIT_SOURCE", "bench_altitude", "bench_plan", "bench_render",
           "bench_replan", "bench_service", "machine_info", "self_test"]
