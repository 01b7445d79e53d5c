"""The service's limits block: one definition each, served as documented, shared where it must be."""

from __future__ import annotations

import inspect

from greedy_perspectives import client, scenario, wire
from greedy_perspectives.service import limits, serve

from .service_support import ROOT


def test_the_served_limits_are_the_named_constants_with_units_in_their_keys():
    assert limits.LIMITS == {
        "max_queries_per_request": limits.MAX_QUERIES, "max_body_bytes": limits.MAX_BODY_BYTES,
        "max_pending_queries": limits.MAX_PENDING_QUERIES, "coalesce_queries": limits.COALESCE_QUERIES,
        "max_render_side_px": limits.MAX_RENDER_SIDE, "max_altitude_m": limits.MAX_ALTITUDE,
        "max_abs_yaw_rad": limits.MAX_ABS_YAW, "graceful_shutdown_s": limits.GRACEFUL_SECONDS}
    assert limits.COALESCE_QUERIES >= limits.MAX_QUERIES  # a full request always fits one batch
    assert limits.MAX_PENDING_QUERIES >= limits.COALESCE_QUERIES


def test_the_pose_box_is_the_scenarios_and_the_port_is_the_clients():
    assert (limits.MAX_ALTITUDE, limits.MAX_ABS_YAW) == (scenario.MAX_ALTITUDE, scenario.MAX_ABS_YAW)
    assert limits.DEFAULT_PORT == wire.DEFAULT_PORT == 8765
    assert inspect.signature(serve).parameters["port"].default == limits.DEFAULT_PORT
    assert inspect.signature(client.OracleClient).parameters["url"].default == f"http://127.0.0.1:{limits.DEFAULT_PORT}"


def test_docs_service_md_lists_the_limits_with_these_values():
    text = (ROOT / "docs" / "service.md").read_text()
    for row in (f"| views per request | {limits.MAX_QUERIES} |",
                f"| request body | {limits.MAX_BODY_BYTES // (1024 * 1024)} MiB |",
                f"| queued views | {limits.MAX_PENDING_QUERIES} |",
                f"| views per worker batch | {limits.COALESCE_QUERIES} |",
                f"| rendered side | {limits.MAX_RENDER_SIDE} px |",
                f"| inline cameras kept in memory | {limits.MAX_INLINE_CAMERAS} per scenario",
                f"| continuous-pose memo | {limits.MAX_MEMO_POSES:,} entries per camera",
                f"| concurrent connections | {limits.MAX_CONNECTIONS} ",
                f"| request head | {limits.HEAD_SECONDS} s from the connection opening",
                f"| request body | {limits.BODY_SECONDS} s from the head",
                f"| idle keep-alive | {limits.KEEP_ALIVE_SECONDS} s between requests",
                f"| graceful shutdown | {limits.GRACEFUL_SECONDS} s "):
        assert row in text, row
