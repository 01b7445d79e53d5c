"""procs.ProcessMap: jobs in ``python -c`` children, outcomes in job order, failures per job, and
a caller's script without a main guard is never run again (multiprocessing's spawn would)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from greedy_perspectives.procs import Outcome, ProcessMap


def test_outcomes_come_back_in_job_order_with_each_failure_its_own():
    jobs = [4.0, -1.0, 9.0, 16.0, 25.0]
    with ProcessMap("math:sqrt", jobs, processes=2, chunk=2) as done:
        got = list(done)
    assert got[0] == Outcome(2.0) and got[2:] == [Outcome(3.0), Outcome(4.0), Outcome(5.0)]
    assert got[1] == Outcome(error="ValueError: math domain error")  # the other jobs go on


def test_what_a_job_prints_does_not_spoil_the_answers():
    with ProcessMap("builtins:print", ["to stdout"], processes=1) as done:
        assert list(done) == [Outcome(None)]  # print's None, though the job wrote to stdout


def test_a_child_that_dies_fails_every_job_of_its_chunk_with_its_exit_code():
    with ProcessMap("os:_exit", [3, 0], processes=1, chunk=2) as done:
        a, b = list(done)
    assert a == b and a.error is not None and a.error.startswith("WorkerError: the worker process ended with code 3")


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="processes and chunk must be >= 1"):
        ProcessMap("math:sqrt", [1.0], processes=0)


def _guardless(tmp_path, body: str, timeout: float) -> tuple[subprocess.CompletedProcess, str]:
    """Run a script without a main guard: it appends a line to a file, then runs ``body``.
    Returns the finished process and the file's text (one line per time the script ran)."""
    marks = tmp_path / "marks.txt"
    script = tmp_path / "script.py"
    script.write_text(f"with open({str(marks)!r}, 'a') as f:\n    f.write('ran\\n')\n" + textwrap.dedent(body))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return proc, marks.read_text()


def test_a_script_without_a_main_guard_runs_once(tmp_path):
    proc, marks = _guardless(tmp_path, """
        from greedy_perspectives.procs import ProcessMap
        print([o.value for o in ProcessMap("math:sqrt", [1.0, 4.0, 9.0], processes=2)])
    """, timeout=120)
    assert proc.stdout.strip() == "[1.0, 2.0, 3.0]"
    assert marks == "ran\n"  # spawn or forkserver children would have added a line each


def test_no_main_in_children_hides_the_main_file_and_spec_and_puts_them_back():
    from greedy_perspectives.procs import no_main_in_children

    main = sys.modules["__main__"]
    before = (getattr(main, "__file__", None), getattr(main, "__spec__", None))
    with no_main_in_children():
        assert not hasattr(main, "__file__") and main.__spec__ is None
    assert (getattr(main, "__file__", None), getattr(main, "__spec__", None)) == before


def test_a_sweep_from_a_script_without_a_main_guard_runs_the_script_once(tmp_path):
    proc, marks = _guardless(tmp_path, f"""
        from greedy_perspectives.runs.sweep import sweep
        from greedy_perspectives.runs.tasks import make_tasks
        rep = sweep(make_tasks(["corridor"], ["nocol"], [0, 1]), {str(tmp_path / "out")!r}, workers=2,
                    cache_dir={str(tmp_path / "cache")!r})
        print(len(rep.done), len(rep.failed))
    """, timeout=300)
    assert proc.stdout.split() == ["2", "0"]  # both runs done in the two workers (spawn failed them all before)
    assert marks == "ran\n"
