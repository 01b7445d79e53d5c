"""``bench render|plan|altitude|service|replan|executors|all``: the benchmarks of
:mod:`greedy_perspectives.bench`, as JSON.

Each command calls one benchmark function with the top-level ``--gl`` backend, prints a readable
summary (or the JSON with ``--json``) and with ``-o`` also writes the JSON; progress goes to the
log (stderr, silenced by ``-q`` and by ``--json``).
"""

from __future__ import annotations

import json
from collections.abc import Callable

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
@click.option("--sweep-steps", default=2, show_default=True, type=click.IntRange(min=0),
              help="Time steps of the whole-step sweeps of the five paper scenarios (0: none).")
@click.option("--json", "as_json", is_flag=True,
              help="Print one JSON object keyed by scenario (plus sweeps, sweep_steps, renderer).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
def bench_render_cmd(names: tuple[str, ...], sample: int, rounds: int, sweep_steps: int, as_json: bool,
                     output: str | None) -> None:
    """States/s of the naive full-frame path and of the planning path, and their ratio."""
    from ..bench import bench_render
    from ..bench.render import scenario_records

    res = bench_render(tuple(names), sample=sample, rounds=rounds, backend=options().gl,
                       progress=None if as_json else log.info, sweep_steps=sweep_steps)
    _emit(res, as_json, output)
    if not as_json:
        for name, rate in res.get("sweeps", {}).items():
            click.echo(f"{name}: whole-step sweep {rate:,.0f} states/s ({res['sweep_steps']} time steps)")
        if "two_process" in res:
            click.echo(_two_process_line(res["two_process"]))
        for line in _pass_lines(res.get("passes")):
            click.echo(line)
        for name, r in scenario_records(res).items():
            click.echo(f"{name}: naive {r['naive_states_per_s']:,.0f} states/s, planning path "
                       f"{r['states_per_s']:,.0f} states/s, ratio {r['ratio']:.1f}x; full sweep "
                       f"{r['sweep_states_per_s']:,.0f} states/s; read-back vs compute reduction "
                       f"{r['readback_vs_compute']:.2f}x; counts equal reference: {r['counts_equal_reference']}")


def _pass_lines(passes: dict | None) -> list[str]:
    """``bench render``'s pass prices and, per sweep, passes per state and the share they explain."""
    if not passes:
        return []
    c = passes["costs"]
    lines = [f"one scissored pass on this driver: clear + read-back {c['clear_read_us']:.1f} us, a draw "
             f"{c['draw_us']:.1f} us, {c['pixel_ns']:.1f} ns per pixel cleared and read, "
             f"{c['fragment_ns']:.1f} ns per fragment"]
    for name, m in passes["sweeps"].items():
        fixed = "" if m["fixed_price_share"] is None else (
            f"; fixed prices {100 * m['fixed_price_share']:.0f} %, pixels {100 * m['pixel_price_share']:.0f} % of it, "
            f"the rest {m['rest_us_per_pass']:.0f} us per pass")
        lines.append(f"{name}: {m['passes_per_state']:.2f} passes per state of {m['mean_pass_px']:,.0f} px "
                     f"({100 * m['rasterised_share']:.0f} % of states rasterised); CPU planning "
                     f"{m['plan_seconds']:.2f} s, drawing {m['draw_seconds']:.2f} s ({m['draw_us_per_pass']:.0f} us "
                     f"per pass){fixed}")
    return lines


def _two_process_line(tp: dict) -> str:
    """The two-render-process sweep of ``bench render`` as one line, with the machine's ceiling and
    the helper's waiting share."""
    waited = tp.get("helper_waiting_share")
    helper = "" if waited is None else f"; the helper waited {100 * waited:.1f} % of its time for pieces"
    return (f"two render processes, {tp['scenario']} sweep: {tp['two_processes']:,.0f} vs {tp['one_process']:,.0f} "
            f"states/s, {tp['speedup']:.2f}x (target >= 1.8x; two busy processes got {tp['cpu_scaling']:.2f}x "
            f"of one from this machine at the time{helper})")


def _cold_plan_options(fn: Callable[..., None]) -> Callable[..., None]:
    """The options of the cold-plan benchmarks (``bench plan``, ``bench altitude``)."""
    fn = input_errors(start="--start", rounds="--rounds")(fn)
    for option in reversed([
            click.option("--scenario", "name", default="split", show_default=True),
            click.option("--start", default=0, show_default=True),
            click.option("--rounds", default=3, show_default=True, type=click.IntRange(min=1)),
            click.option("--json", "as_json", is_flag=True, help="Print the result as JSON."),
            click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
                         help="Also write the JSON here.")]):
        fn = option(fn)
    return fn


def _plan_line(res: dict) -> str:
    extra = (f"; the authors' C++ planner: about {res['authors_cpp_seconds']:.0f} s (a recorded reference, "
             f"not measured here)" if res["authors_cpp_seconds"] else "")
    return (f"plan {res['scenario']} start {res['start']} ({res['robots']} robots): cold cache "
            f"{res['cold_seconds']:.2f} s, warm disk cache {res['warm_disk_seconds']:.2f} s, warm memory "
            f"{res['warm_memory_seconds']:.2f} s; cold with two render processes "
            f"{res['cold_two_process_seconds']:.2f} s ({res['two_process_speedup']:.2f}x){extra}")


@bench.command("plan")
@_cold_plan_options
def bench_plan_cmd(name: str, start: int, rounds: int, as_json: bool, output: str | None) -> None:
    """Wall time to plan a scenario with a cold and a warm oracle cache."""
    from ..bench import bench_plan

    res = bench_plan(name, start, rounds=rounds, backend=options().gl, progress=None if as_json else log.info)
    _emit(res, as_json, output)
    if not as_json:
        click.echo(_plan_line(res))


def _altitude_line(res: dict) -> str:
    return (f"altitude {res['scenario']} start {res['start']}: cold {res['single_cold_seconds']:.2f} s at one "
            f"altitude, {res['levels_cold_seconds']:.2f} s at {'/'.join(f'{z:g}' for z in res['altitudes'])} m: "
            f"{res['ratio']:.2f}x with {res['render_processes']} render "
            f"{'process' if res['render_processes'] == 1 else 'processes'}, as plan does (target <= "
            f"{res['target_ratio']:g}x); one process {res['one_process']['ratio']:.2f}x; views rendered "
            f"{res['rendered_ratio']:.2f}x")


@bench.command("altitude")
@_cold_plan_options
def bench_altitude_cmd(name: str, start: int, rounds: int, as_json: bool, output: str | None) -> None:
    """Cold plan with altitudes 3/5/7 m against one altitude, interleaved in one run."""
    from ..bench import bench_altitude

    res = bench_altitude(name, start, rounds=rounds, backend=options().gl, progress=None if as_json else log.info)
    _emit(res, as_json, output)
    if not as_json:
        click.echo(_altitude_line(res))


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


def _replan_lines(res: dict) -> list[str]:
    lines = []
    for c in res["cases"]:
        q, sp = c["replan_seconds"], c["split_seconds"]
        target = "" if c["target_p95_seconds"] is None else (
            f"; target p95 <= {c['target_p95_seconds']} s: {'met' if c['meets_target'] else 'MISSED'}")
        lines.append(f"replan {c['scenario']} ({c['robots']} robots) W={c['window']}: p50 {q['p50']:.3f} s, "
                     f"p95 {q['p95']:.3f} s, max {q['max']:.3f} s; {c['rendered_per_replan']['mean']:,.0f} states "
                     f"rendered per replan; render {sp['render']:.2f} s, build {sp['build']:.2f} s, solve "
                     f"{sp['solve']:.2f} s, other {sp['other']:.2f} s of {sp['total']:.2f} s{target}")
    return lines


@bench.command("replan")
@click.option("--case", "cases", multiple=True, default=None,
              help="SCENARIO:W, repeatable (default: split:8 split:15 large:6 forest:8).")
@click.option("--json", "as_json", is_flag=True, help="Print the JSON.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
def bench_replan_cmd(cases: tuple[str, ...], as_json: bool, output: str | None) -> None:
    """Receding-horizon replan latency (K = 1, constant-velocity, cold cache) per scenario and window."""
    from ..bench import bench_replan
    from ..bench.replan import REPLAN_CASES

    try:
        parsed = tuple((c.split(":")[0], int(c.split(":")[1])) for c in cases) if cases else REPLAN_CASES
    except (IndexError, ValueError):
        raise click.BadParameter(f"expected SCENARIO:W, got {cases!r}", param_hint="--case") from None
    res = bench_replan(parsed, backend=options().gl, progress=None if as_json else log.info)
    _emit(res, as_json, output)
    if not as_json:
        for line in _replan_lines(res):
            click.echo(line)


@bench.command("executors")
@click.option("--rounds", default=2, show_default=True, type=click.IntRange(min=1))
@click.option("--executor", "executors", multiple=True, type=click.Choice(["local", "ray"]), default=("local", "ray"),
              show_default=True, help="Executors to compare (repeat the option).")
@click.option("--scenario", "names", multiple=True, default=("split", "merge", "corridor", "forest"),
              show_default=True)
@click.option("--doc", type=click.Path(dir_okay=False, exists=True), default=None,
              help="Write the table between the markers of this file (docs/scaling.md).")
@click.option("--json", "as_json", is_flag=True, help="Print the JSON record.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Also write the JSON here.")
@input_errors(doc="--doc", rounds="--rounds")
def bench_executors_cmd(rounds: int, executors: tuple[str, ...], names: tuple[str, ...], doc: str | None,
                        as_json: bool, output: str | None) -> None:
    """One sweep with 1 and 2 workers, local and Ray, cold and warm: wall, work, views rendered."""
    from pathlib import Path

    from ..bench.executors import bench_executors, executors_table, splice
    from ..files import write_text_atomic

    if doc:  # refuse a file without markers before minutes of sweeps
        splice(Path(doc).read_text(), "", doc)
    res = bench_executors(tuple(names), rounds=rounds, executors=executors, backend=options().gl,
                          progress=None if as_json else log.info)
    _emit(res, as_json, output)
    table = executors_table(res)
    if doc:
        write_text_atomic(doc, splice(Path(doc).read_text(), table, doc))
    if not as_json:
        click.echo(table)


@bench.command("all")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default="bench.json", show_default=True)
def bench_all_cmd(output: str) -> None:
    """Every benchmark, one JSON file (what make bench runs)."""
    from ..bench import bench_altitude, bench_plan, bench_render, bench_replan, bench_service, machine_info
    from ..bench.render import scenario_records

    gl = options().gl
    res = {"machine": machine_info(), "render": bench_render(backend=gl, progress=log.info, sweep_steps=2),
           "plan": bench_plan(backend=gl, progress=log.info), "service": bench_service(backend=gl, progress=log.info),
           "replan": bench_replan(backend=gl, progress=log.info),
           "altitude": bench_altitude(backend=gl, progress=log.info)}
    _emit(res, False, output)
    r, p = res["render"], res["plan"]
    for name, v in scenario_records(r).items():
        click.echo(f"render {name}: planning path {v['states_per_s']:,.0f} states/s vs naive "
                   f"{v['naive_states_per_s']:,.0f}: {v['ratio']:.1f}x (sweep {v['sweep_states_per_s']:,.0f} states/s)")
    if "two_process" in r:
        click.echo(_two_process_line(r["two_process"]))
    for line in _pass_lines(r.get("passes")):
        click.echo(f"render {line}")
    click.echo(f"plan split start 0: cold {p['cold_seconds']:.2f} s, warm {p['warm_disk_seconds']:.2f} s "
               f"(the authors' C++: about {p['authors_cpp_seconds']:.0f} s, a recorded reference, not measured here)")
    for line in _service_lines(res["service"]) + _replan_lines(res["replan"]) + [_altitude_line(res["altitude"])]:
        click.echo(line)
    click.echo(f"wrote {output}")
