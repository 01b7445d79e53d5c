"""Bad command lines, one table row each: the arguments, the exit code and the exact last line of
the output (an ``error: ...`` line from the package, or click's ``Error: ...`` usage line). No row
prints a traceback. Every row fails before planning; the ``render -o`` rows render one view.
Issue 11 section 3 added the rows about ranges checked before they are expanded, unwritable
outputs, ``--scale``, the bench options, ``--workers``, ``--address`` and repeated scenarios.
"""

from __future__ import annotations

import os

import pytest
from click.testing import CliRunner

from greedy_perspectives.cli import cli

NOSUCH = "error: nosuch: no such file or shipped scenario; shipped scenarios: corridor, forest, large, merge, split"
SPLIT_STARTS = "start configurations are 0..9"
UNWRITABLE = "/proc/greedy-perspectives-test"  # /proc refuses new entries, even to root
SCALE = "each side must be 1..2048 px (MAX_RENDER_SIDE), so scale must be in 0.00333..5.12"


def usage(option: str, message: str) -> str:
    return f"Error: Invalid value for {option}: {message}"


def bad_start(text: str) -> str:
    return usage("--start", f"expected 'all', K, K-L or K,L,...; got {text!r}")


def out_of_range(text: str) -> str:
    return usage("--start", f"{SPLIT_STARTS}; got {text!r}")


def bad_scale(shown: str) -> str:
    return usage("--scale", f"scale must be a finite number > 0, got {shown}")


# args, exit code, exact last line ("{tmp}" is a fresh folder)
ROWS: list[tuple[str, list[str], int, str]] = [
    # -- ranges are checked before they are expanded --
    ("start range of 2e9", ["plan", "split", "--start", "0-2000000000"], 2,
     out_of_range("0-2000000000")),
    ("start range past the end", ["plan", "split", "--start", "8-12"], 2, out_of_range("8-12")),
    ("start range backwards", ["plan", "split", "--start", "5-3"], 2, out_of_range("5-3")),
    ("start range huge in sweep", ["sweep", "split", "--start", "0-999999999999", "--out", "{tmp}"], 2,
     out_of_range("0-999999999999")),
    ("start range huge in reproduce", ["reproduce", "--only", "split", "--starts", "3-4000000000", "--out", "{tmp}"],
     2, out_of_range("3-4000000000")),
    ("start 10", ["plan", "split", "--start", "10"], 2, out_of_range("10")),
    ("start 0,99", ["plan", "split", "--start", "0,99"], 2, out_of_range("0,99")),
    ("start -1", ["plan", "split", "--start", "-1"], 2, bad_start("-1")),
    ("start abc", ["plan", "split", "--start", "abc"], 2,
     bad_start("abc")),
    ("start empty", ["plan", "split", "--start", ""], 2, bad_start("")),
    ("start 1-", ["plan", "split", "--start", "1-"], 2, bad_start("1-")),
    ("start 1.5", ["plan", "split", "--start", "1.5"], 2,
     bad_start("1.5")),
    # -- outputs the OS refuses: one error line, exit 2 --
    ("plan --out unwritable", ["plan", "split", "--out", UNWRITABLE], 2,
     f"error: cannot write or read {UNWRITABLE}: No such file or directory"),
    ("plan --out under a file", ["plan", "split", "--out", "{tmp}/file/sub"], 2,
     "error: cannot write or read {tmp}/file/sub: Not a directory"),
    ("sweep --out unwritable", ["sweep", "split", "--start", "0", "--out", UNWRITABLE], 2,
     f"error: cannot write or read {UNWRITABLE}: No such file or directory"),
    ("reproduce --out unwritable", ["reproduce", "--only", "split", "--starts", "0", "--no-scaling", "--out",
                                    UNWRITABLE], 2,
     f"error: cannot write or read {UNWRITABLE}: No such file or directory"),
    ("render -o /proc/x.png", ["render", "split", "-o", "/proc/x.png"], 2,
     "error: cannot write or read /proc/x.png: No such file or directory"),
    ("render -o under a file", ["render", "split", "-o", "{tmp}/file/x.png"], 2,
     "error: cannot write or read {tmp}/file: File exists"),
    # -- render --scale: finite, > 0, at most MAX_RENDER_SIDE px per side --
    ("scale 100", ["render", "split", "--scale", "100", "-o", "{tmp}/x.png"], 2,
     usage("--scale", f"scale 100 gives 40000 x 30000 px; {SCALE}")),
    ("scale 5.2", ["render", "split", "--scale", "5.2", "-o", "{tmp}/x.png"], 2,
     usage("--scale", f"scale 5.2 gives 2080 x 1560 px; {SCALE}")),
    ("scale nan", ["render", "split", "--scale", "nan"], 2, bad_scale("nan")),
    ("scale inf", ["render", "split", "--scale", "inf"], 2, bad_scale("inf")),
    ("scale 0", ["render", "split", "--scale", "0"], 2, bad_scale("0")),
    ("scale -1", ["render", "split", "--scale", "-1"], 2, bad_scale("-1")),
    ("scale 0.001", ["render", "split", "--scale", "0.001"], 2,
     usage("--scale", f"scale 0.001 gives 0 x 0 px; {SCALE}")),
    ("scale text", ["render", "split", "--scale", "big"], 2,
     usage("'--scale'", "'big' is not a valid float.")),
    # -- bench options --
    ("bench plan --rounds 0", ["bench", "plan", "--rounds", "0"], 2,
     usage("'--rounds'", "0 is not in the range x>=1.")),
    ("bench plan --rounds -2", ["bench", "plan", "--rounds", "-2"], 2,
     usage("'--rounds'", "-2 is not in the range x>=1.")),
    ("bench plan --start 99", ["bench", "plan", "--start", "99"], 2, usage("--start", "start must be in 0..9")),
    ("bench plan --start -1", ["bench", "plan", "--start", "-1"], 2, usage("--start", "start must be in 0..9")),
    ("bench plan unknown scenario", ["bench", "plan", "--scenario", "nosuch"], 2,
     NOSUCH),
    ("bench render --sample 0", ["bench", "render", "--sample", "0"], 2,
     usage("'--sample'", "0 is not in the range x>=1.")),
    ("bench render --rounds 0", ["bench", "render", "--rounds", "0"], 2,
     usage("'--rounds'", "0 is not in the range x>=1.")),
    ("bench service --batch 0", ["bench", "service", "--batch", "0"], 2,
     usage("'--batch'", "0 is not in the range 1<=x<=4096.")),
    ("bench service --batch 5000", ["bench", "service", "--batch", "5000"], 2,
     usage("'--batch'", "5000 is not in the range 1<=x<=4096.")),
    ("bench service --batches 0", ["bench", "service", "--batches", "0"], 2,
     usage("'--batches'", "0 is not in the range x>=1.")),
    ("bench service --rounds 0", ["bench", "service", "--rounds", "0"], 2,
     usage("'--rounds'", "0 is not in the range x>=1.")),
    # -- sweep and reproduce options --
    ("sweep --workers -3", ["sweep", "split", "--workers", "-3", "--out", "{tmp}"], 2,
     usage("'--workers'", "-3 is not in the range x>=1.")),
    ("sweep --workers 0", ["sweep", "split", "--workers", "0", "--out", "{tmp}"], 2,
     usage("'--workers'", "0 is not in the range x>=1.")),
    ("reproduce --workers -3", ["reproduce", "--workers", "-3", "--out", "{tmp}"], 2,
     usage("'--workers'", "-3 is not in the range x>=1.")),
    ("sweep --address without ray", ["sweep", "split", "--address", "head:6379", "--out", "{tmp}"], 2,
     "Error: --address is the Ray cluster's: give it with --executor ray"),
    ("reproduce --address without ray", ["reproduce", "--address", "head:6379", "--out", "{tmp}"], 2,
     "Error: --address is the Ray cluster's: give it with --executor ray"),
    ("sweep the same scenario twice", ["sweep", "split", "merge", "split", "--out", "{tmp}"], 2,
     usage("SCENARIOS", "scenario 'split' is given twice (split and split); its runs would overwrite each other")),
    ("sweep a name and its folder", ["sweep", "split", "{root}/scenarios/split", "--out", "{tmp}"], 2,
     usage("SCENARIOS", "scenario 'split' is given twice (split and {root}/scenarios/split); its runs would "
                        "overwrite each other")),
    ("sweep unknown planner", ["sweep", "split", "--planner", "greedy"], 2,
     usage("'--planner'", "'greedy' is not one of 'sequential', 'nocol', 'round-robin', 'formation', 'exact', "
                          "'receding', 'formation-tracking'.")),
    ("sweep unknown executor", ["sweep", "split", "--executor", "slurm"], 2,
     usage("'--executor'", "'slurm' is not one of 'local', 'ray'.")),
    ("sweep without scenarios", ["sweep"], 2, "Error: Missing argument 'SCENARIOS...'."),
    ("reproduce --only nosuch", ["reproduce", "--only", "nosuch", "--out", "{tmp}"], 2,
     usage("--only", "unknown scenario(s) nosuch; expected some of split, large, merge, corridor, forest")),
    # -- plan and render arguments (held before issue 11) --
    ("plan unknown scenario", ["plan", "nosuch"], 2,
     NOSUCH),
    ("plan unknown planner", ["plan", "split", "--planner", "x"], 2,
     usage("'--planner'", "'x' is not one of 'sequential', 'nocol', 'round-robin', 'formation', 'exact', 'receding', "
                          "'formation-tracking'.")),
    ("render --robot 9", ["render", "split", "--robot", "9"], 2, usage("--robot", "robot must be in 0..3")),
    ("render --t 99", ["render", "split", "--t", "99"], 2, usage("--t", "t must be in 0..14")),
    ("render --start 99", ["render", "split", "--start", "99"], 2, usage("--start", "start must be in 0..9")),
    ("render --state of two", ["render", "split", "--state", "1,2"], 2,
     usage("--state", "expected 3 finite comma-separated numbers x,y,heading, got '1,2'")),
    ("render --state not integers", ["render", "split", "--state", "1.5,2,0"], 2,
     usage("--state", "cell indices and heading must be integers")),
    ("render --pose nan", ["render", "split", "--pose", "1,2,nan,0"], 2,
     usage("--pose", "expected 4 finite comma-separated numbers x,y,z,yaw, got '1,2,nan,0'")),
    ("render --pose text", ["render", "split", "--pose", "a,b,c,d"], 2,
     usage("--pose", "expected 4 comma-separated numbers x,y,z,yaw, got 'a,b,c,d'")),
    ("render state and pose", ["render", "split", "--state", "1,2,0", "--pose", "1,2,5,0"], 2,
     "Error: give --state or --pose, not both"),
    ("scenario show unknown", ["scenario", "show", "nosuch"], 2,
     NOSUCH),
    ("unknown command", ["plann"], 2, "Error: No such command 'plann'. Did you mean 'plan'?"),
    ("unknown backend", ["--gl", "vulkan", "doctor"], 2,
     usage("'--gl'", "unknown OpenGL backend 'vulkan'; expected one of auto, egl, osmesa, glfw or egl:N")),
    # -- serve's read deadlines (refused before anything binds) --
    ("serve --read-timeout 0", ["serve", "split", "--read-timeout", "0"], 2,
     usage("'--read-timeout'", "0 is not in the range x>=1.")),
    ("serve --read-timeout fraction", ["serve", "split", "--read-timeout", "1.5"], 2,
     usage("'--read-timeout'", "'1.5' is not a valid integer range.")),
    ("study receding unknown scenario", ["study", "receding", "--only", "nope", "--out", "{tmp}"], 2,
     usage("--only", "unknown scenario(s) nope; expected some of split, large, merge, corridor, forest")),
    ("study receding start 12", ["study", "receding", "--starts", "12", "--out", "{tmp}"], 2,
     usage("--starts", f"{SPLIT_STARTS}; got '12'")),
    ("study exact --workers 0", ["study", "exact", "--workers", "0", "--out", "{tmp}"], 2,
     usage("'--workers'", "0 is not in the range x>=1.")),
    ("serve --read-timeout past the limit", ["serve", "split", "--read-timeout", "4000"], 2,
     "error: --read-timeout must be 1..3600 s (MAX_READ_TIMEOUT), got 4000"),
]


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    (d / "file").write_text("a file, not a folder")
    return d


def test_the_table_has_one_row_per_kind():
    assert len({r[0] for r in ROWS}) == len(ROWS) >= 50


@pytest.mark.parametrize("what,args,code,last", ROWS, ids=[r[0] for r in ROWS])
def test_bad_command_line(tmp, tmp_path, what, args, code, last):
    from .conftest import ROOT

    fill = {"tmp": str(tmp_path), "root": str(ROOT)}
    (tmp_path / "file").write_text("a file, not a folder")
    args = [a.format(**fill) for a in args]
    r = CliRunner().invoke(cli, ["--cache-dir", str(tmp / "cache"), *args])
    assert r.exit_code == code, r.output
    assert not isinstance(r.exception, Exception) or isinstance(r.exception, SystemExit), r.exception
    assert "Traceback" not in r.output
    assert r.output.strip().splitlines()[-1] == last.format(**fill)
    assert not os.path.exists("/proc/x.png")
