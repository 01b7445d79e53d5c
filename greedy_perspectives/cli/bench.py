"""``bench render|plan|service|all``: the benchmarks of :mod:`greedy_perspectives.bench`, as JSON.

Each command calls one benchmark function with the top-level ``--gl`` backend, prints a readable
summary (or the JSON with ``--json``) and with ``-o`` also writes the JSON; progress goes to the
log (stderr, silenced by ``-q`` and by ``--json``).
"""

from __future__ import annotations

import json

import click

from .common import Group, input_errors, log, options

__all__ = ["bench"]


@click.group(cls=Group)
def bench() -> None:
    """Benchmarks; results are JSON (make bench writes bench.json)."""


def _emit(res: dict, as_json: bool, output: str | None) -> None:
    from ..files import write_text_atomic

    text = json.dumps(res, indent=2, sort_keys=True)
    if output:
        write_text_atomic(output, text + "\n")
    if as_json:
        click.echo(text)


@bench.command("render")
@click.option("--scenario", "names", multiple=True, default=("split", "forest"), show_default=True)
@click.option("--sample", default=200, show_default=True, type=click.IntRange(min=1), help="Random states per round.")
@click.option("--rounds", default=3, show_default=True, type=click.IntRange(min=1))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object keyed by scenario.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
def bench_render_cmd(names: tuple[str, ...], sample: int, rounds: int, as_json: bool, output: str | None) -> None:
    """States/s of the naive full-frame path and of the planning path, and their ratio."""
    from ..bench import bench_render

    res = bench_render(tuple(names), sample=sample, rounds=rounds, backend=options().gl,
                       progress=None if as_json else log.info)
    _emit(res, as_json, output)
    if not as_json:
        for name, r in res.items():
            click.echo(f"{name}: naive {r['naive_states_per_s']:,.0f} states/s, planning path "
                       f"{r['states_per_s']:,.0f} states/s, ratio {r['ratio']:.1f}x; full sweep "
                       f"{r['sweep_states_per_s']:,.0f} states/s; read-back vs compute reduction "
                       f"{r['readback_vs_compute']:.2f}x; counts equal reference: {r['counts_equal_reference']}")


def _plan_line(res: dict) -> str:
    extra = (f"; the authors' C++ planner takes about {res['authors_cpp_seconds']:.0f} s: "
             f"{res['speedup_vs_authors_cold']:.0f}x" if res["authors_cpp_seconds"] else "")
    return (f"plan {res['scenario']} start {res['start']} ({res['robots']} robots): cold cache "
            f"{res['cold_seconds']:.2f} s, warm disk cache {res['warm_disk_seconds']:.2f} s, warm memory "
            f"{res['warm_memory_seconds']:.2f} s{extra}")


@bench.command("plan")
@click.option("--scenario", "name", default="split", show_default=True)
@click.option("--start", default=0, show_default=True)
@click.option("--rounds", default=3, show_default=True, type=click.IntRange(min=1))
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
@input_errors(start="--start", rounds="--rounds")
def bench_plan_cmd(name: str, start: int, rounds: int, as_json: bool, output: str | None) -> None:
    """Wall time to plan a scenario with a cold and a warm oracle cache."""
    from ..bench import bench_plan

    res = bench_plan(name, start, rounds=rounds, backend=options().gl, progress=None if as_json else log.info)
    _emit(res, as_json, output)
    if not as_json:
        click.echo(_plan_line(res))


def _service_lines(res: dict) -> list[str]:
    out = []
    for size, r in (res.get("by_batch") or {str(res["batch"]): res}).items():
        for kind in ("states", "poses"):
            v = r[kind]
            out.append(f"service {res['scenario']} {kind}, batch {size}: warm HTTP {v['http_views_per_s']:,.0f} "
                       f"views/s (json {v['http_json_views_per_s']:,.0f}, {res['clients']} clients "
                       f"{v['http_clients_views_per_s']:,.0f}) vs in-process {v['inprocess_views_per_s']:,.0f}: "
                       f"{v['ratio']:.1f}x; cold {v['cold_http_views_per_s']:,.0f} vs "
                       f"{v['cold_inprocess_views_per_s']:,.0f}: {v['cold_ratio']:.2f}x; bit-equal {v['bit_equal']}")
    return out


@bench.command("service")
@click.option("--scenario", "name", default="split", show_default=True)
@click.option("--batch", default=256, show_default=True, type=click.IntRange(1, 4096), help="Views per request.")
@click.option("--batches", default=8, show_default=True, type=click.IntRange(min=1), help="Requests per pass.")
@click.option("--rounds", default=5, show_default=True, type=click.IntRange(min=1), help="Interleaved warm rounds.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
def bench_service_cmd(name: str, batch: int, batches: int, rounds: int, as_json: bool, output: str | None) -> None:
    """Views/s over HTTP (serve in a subprocess) next to the in-process oracle, warm and cold."""
    from ..bench import bench_service

    res = bench_service(name, batch=batch, batches=batches, rounds=rounds, backend=options().gl,
                        progress=None if as_json else log.info)
    _emit(res, as_json, output)
    if not as_json:
        for line in _service_lines(res):
            click.echo(line)


@bench.command("all")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default="bench.json", show_default=True)
def bench_all_cmd(output: str) -> None:
    """Every benchmark, one JSON file (what make bench runs)."""
    from ..bench import bench_plan, bench_render, bench_service, machine_info

    gl = options().gl
    res = {"machine": machine_info(), "render": bench_render(backend=gl, progress=log.info),
           "plan": bench_plan(backend=gl, progress=log.info), "service": bench_service(backend=gl, progress=log.info)}
    _emit(res, False, output)
    r, p = res["render"], res["plan"]
    for name, v in r.items():
        click.echo(f"render {name}: planning path {v['states_per_s']:,.0f} states/s vs naive "
                   f"{v['naive_states_per_s']:,.0f}: {v['ratio']:.1f}x (sweep {v['sweep_states_per_s']:,.0f} states/s)")
    click.echo(f"plan split start 0: cold {p['cold_seconds']:.2f} s, warm {p['warm_disk_seconds']:.2f} s "
               f"({p['speedup_vs_authors_cold']:.0f}x faster than the authors' ~300 s)")
    for line in _service_lines(res["service"]):
        click.echo(line)
    click.echo(f"wrote {output}")
