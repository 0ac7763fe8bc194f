"""ROS domain ids of concurrent pytest runs: claimed with a lock, never shared."""

import fcntl
import os
import subprocess
import sys
import textwrap

import pytest
from conftest import DOMAIN_ID, DOMAIN_LOCK_DIR, _DOMAIN_LOCK, claim_domain_id


def test_claims_skip_held_ids_and_free_ones_are_reused(tmp_path):
    first, lock_a = claim_domain_id(tmp_path, candidates=[150, 151], start=0)
    second, lock_b = claim_domain_id(tmp_path, candidates=[150, 151], start=0)
    assert (first, second) == (150, 151)
    with pytest.raises(RuntimeError, match="every ROS domain id in 150..151 is held"):
        claim_domain_id(tmp_path, candidates=[150, 151], start=0)
    lock_a.close()  # that run ended
    again, lock_c = claim_domain_id(tmp_path, candidates=[150, 151], start=0)
    assert again == 150
    lock_b.close()
    lock_c.close()


@pytest.mark.system
def test_a_domain_held_by_another_process_is_not_claimed_until_it_exits(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import fcntl, sys
            f = open({str(tmp_path / 'domain-160.lock')!r}, "a+")
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            print("held", flush=True)
            sys.stdin.read()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        domain, lock = claim_domain_id(tmp_path, candidates=[160, 161], start=0)
        assert domain == 161
        lock.close()
    finally:
        holder.stdin.close()
        assert holder.wait(timeout=30) == 0
    domain, lock = claim_domain_id(tmp_path, candidates=[160, 161], start=0)
    assert domain == 160
    lock.close()


def test_this_session_holds_the_lock_of_its_domain():
    if _DOMAIN_LOCK is None:
        pytest.skip("TOAS_TEST_DOMAIN_ID set by hand: no lock taken")
    assert os.environ["ROS_DOMAIN_ID"] == str(DOMAIN_ID)
    with open(DOMAIN_LOCK_DIR / f"domain-{DOMAIN_ID}.lock", "a+") as other:
        with pytest.raises(BlockingIOError):
            fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
