"""Bad HTTP requests, one table row each: method, path, body, the exact status, and the exact
message (or header). Issue 11 section 3 added the prior's 413 message (it said "limit of 4096")
and the ``Allow`` header of 405 answers."""

from __future__ import annotations

import http.client
import json

import pytest

from . import service_support as sup

PRIOR = "/scenarios/split/view-reward"
ROW = [0.0] * 24

# method, path, body, status, exact message, (header, value) or None
ROWS = [
    ("prior-over-100000-rows", "POST", PRIOR, json.dumps({"views": [], "prior": [[0.0]] * 100_001}), 413,
     "prior: more than the limit of 100000 rows", None),
    ("get-on-densities", "GET", "/scenarios/split/densities", None, 405, "path: Method Not Allowed", ("Allow", "POST")),
    ("put-on-densities", "PUT", "/scenarios/split/densities", "{}", 405, "path: Method Not Allowed", ("Allow", "POST")),
    ("delete-on-view-reward", "DELETE", PRIOR, None, 405, "path: Method Not Allowed", ("Allow", "POST")),
    ("post-on-health", "POST", "/health", "{}", 405, "path: Method Not Allowed", ("Allow", "GET")),
]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with sup.thread_server(["split"], tmp_path_factory.mktemp("service-cache")) as srv:
        yield srv


@pytest.mark.parametrize("what,method,path,body,status,message,header", ROWS, ids=[r[0] for r in ROWS])
def test_bad_request(server, what, method, path, body, status, message, header):
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
    try:
        conn.request(method, path, body=body, headers={"Content-Type": "application/json"})
        resp = conn.getresponse()
        err = json.loads(resp.read())
        assert (resp.status, err["message"]) == (status, message)
        if header is not None:
            assert resp.getheader(header[0]) == header[1]
    finally:
        conn.close()
