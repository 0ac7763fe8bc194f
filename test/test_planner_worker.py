"""The planning worker process: same results as in-process, deadlines, recovery."""

import os
import signal

import numpy as np
import pytest
from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.worker import PlanWorker, WorkerStatus

#: Every test here talks to a worker process.
pytestmark = pytest.mark.system

#: Generous: a worker start imports numpy/scipy on a loaded machine.
DEADLINE_S = 120.0


@pytest.fixture(scope="module")
def worker():
    w = PlanWorker(memory_limit_bytes=3_000_000_000)
    yield w
    w.close()


def test_worker_result_equals_the_in_process_plan(worker):
    request = PlanRequest(curve=load_curve("diamond"), method="toas", seed=3)
    outcome = worker.run(request, DEADLINE_S)
    assert outcome.status is WorkerStatus.DONE, outcome.message
    reference = plan(request)
    assert outcome.result.status is reference.status
    np.testing.assert_array_equal(outcome.result.trajectory.q, reference.trajectory.q)
    np.testing.assert_array_equal(outcome.result.trajectory.t, reference.trajectory.t)
    assert outcome.result.trajectory.duration == reference.trajectory.duration


def test_invalid_request_is_reported_and_the_worker_keeps_serving(worker):
    pid = worker.pid
    outcome = worker.run(PlanRequest(curve=load_curve("diamond"), v_start=5.0), DEADLINE_S)
    assert outcome.status is WorkerStatus.INVALID
    assert "v_start" in outcome.message
    assert worker.pid == pid  # not restarted for a ValueError


def test_deadline_kills_the_worker_and_the_next_call_gets_a_fresh_one(worker):
    # The butterfly takes seconds; 10 ms cannot be met on any machine.
    restarts = worker.restarts
    outcome = worker.run(PlanRequest(curve=load_curve("butterfly"), method="toas"), 0.01)
    assert outcome.status is WorkerStatus.TIMEOUT
    good = worker.run(PlanRequest(curve=load_curve("diamond"), method="bla"), DEADLINE_S)
    assert good.status is WorkerStatus.DONE and good.result.ok
    assert worker.restarts == restarts + 1


def test_a_worker_that_dies_is_reported_and_replaced(worker):
    assert worker.run(PlanRequest(curve=load_curve("diamond"), method="bla"),
                      DEADLINE_S).status is WorkerStatus.DONE
    os.kill(worker.pid, signal.SIGKILL)
    outcome = worker.run(PlanRequest(curve=load_curve("diamond"), method="bla"), DEADLINE_S)
    # Either the death is noticed before sending (a restart, DONE) or while
    # waiting for the reply (RESOURCES); never a hang or an exception.
    assert outcome.status in (WorkerStatus.DONE, WorkerStatus.RESOURCES)
    again = worker.run(PlanRequest(curve=load_curve("diamond"), method="bla"), DEADLINE_S)
    assert again.status is WorkerStatus.DONE


def test_memory_limit_is_applied_in_the_worker_only(worker):
    worker.run(PlanRequest(curve=load_curve("diamond"), method="bla"), DEADLINE_S)
    with open(f"/proc/{worker.pid}/limits") as f:
        line = next(row for row in f if row.startswith("Max address space"))
    assert line.split()[3] == "3000000000"
    with open("/proc/self/limits") as f:
        mine = next(row for row in f if row.startswith("Max address space"))
    assert mine.split()[3] != "3000000000"
