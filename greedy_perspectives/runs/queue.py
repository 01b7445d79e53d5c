"""The one hand-out order of a sweep's runs, shared by the local process pool and the Ray executor.

Runs are grouped by ``(fresh_cache, scenario)`` in the order the groups first appear, each group
keeping the order its runs were given in. A worker keeps to the group it has been working on, so
its oracle's in-memory table stays warm; when that group is used up (or on its first run) it joins
the group with the fewest workers, ties broken by the earlier group. Two workers starting on two
scenarios thus render each scenario's views once, where two workers on one scenario, both with
cold caches, would render many views twice (measured in ``docs/scaling.md``). With one worker the
hand-out order is exactly the given order of the runs, grouped.

A *worker* is any hashable token: a Ray actor handle, or a local pool's slot number.
"""

from __future__ import annotations

from collections.abc import Hashable

from .tasks import Task

__all__ = ["WorkQueue"]

_Group = tuple[bool, str]


class WorkQueue:
    """The runs still to hand out (see the module docstring for the order)."""

    def __init__(self, tasks: list[Task]):
        self.groups: dict[_Group, list[Task]] = {}
        for t in tasks:
            self.groups.setdefault((t.fresh_cache, t.scenario), []).append(t)
        for g in self.groups.values():
            g.reverse()  # pop() from the end keeps the order
        self.group_of: dict[Hashable, _Group] = {}  # worker -> the group it works on
        self.busy: dict[_Group, int] = {k: 0 for k in self.groups}

    def __len__(self) -> int:
        return sum(len(g) for g in self.groups.values())

    def take(self, worker: Hashable) -> Task:
        """The next run for ``worker`` (the queue must not be empty)."""
        key = self.group_of.get(worker)
        if key is None or not self.groups[key]:
            order = list(self.groups)
            key = min((k for k in order if self.groups[k]), key=lambda k: (self.busy[k], order.index(k)))
            self.forget(worker)
            self.group_of[worker] = key
            self.busy[key] += 1
        return self.groups[key].pop()

    def pop_any(self) -> Task:
        """Some run left (the queue must not be empty), for failing the rest when no worker is left."""
        return next(g for g in self.groups.values() if g).pop()

    def forget(self, worker: Hashable) -> None:
        """``worker`` is gone (dead, or moving to another group): its group has one worker fewer."""
        key = self.group_of.pop(worker, None)
        if key is not None:
            self.busy[key] -= 1
