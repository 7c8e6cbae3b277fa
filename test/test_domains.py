"""Domain ids claimed host-wide: two claimants (two suites, a grid beside a benchmark) never
hold the same id, and a released or exited holder frees it."""
import subprocess
import sys

import pytest

from dexr_ros.nodes import domains


@pytest.fixture
def locks(tmp_path, monkeypatch):
    monkeypatch.setenv(domains.LOCK_DIR_ENV, str(tmp_path))
    return tmp_path


def test_claims_never_share_an_id_and_a_released_id_is_free_again(locks):
    a = domains.claim_domain(start=7)
    b = domains.claim_domain(start=7)
    assert domains.FIRST <= a.domain_id <= domains.LAST
    assert a.domain_id != b.domain_id
    first = a.domain_id
    a.release()
    with domains.claim_domain(start=7) as c:
        assert c.domain_id == first
    b.release()


def test_an_id_held_by_another_process_is_skipped_until_it_exits(locks):
    code = ('import sys, time; from dexr_ros.nodes import domains; '
            'c = domains.claim_domain(start=7); print(c.domain_id, flush=True); '
            'sys.stdin.readline()')
    other = subprocess.Popen([sys.executable, '-c', code], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        held = int(other.stdout.readline())
        with domains.claim_domain(start=7) as mine:
            assert mine.domain_id != held
    finally:
        other.communicate('\n', timeout=30)
    with domains.claim_domain(start=7) as mine:
        assert mine.domain_id == held


def test_the_tests_own_domain_is_claimed(ros_domain_id):
    with domains.claim_domain(start=ros_domain_id - domains.FIRST) as other:
        assert other.domain_id != ros_domain_id
