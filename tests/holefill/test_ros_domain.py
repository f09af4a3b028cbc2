"""Domain claims: exclusive between processes, nested within one, released on exit."""

from __future__ import annotations

import subprocess
import sys

import pytest
from holefill.errors import DomainInUseError
from holefill.ros_domain import DomainClaim, claim_free_domain, lock_path

_HOLD = """
import sys
from holefill.ros_domain import DomainClaim
with DomainClaim(int(sys.argv[1])):
    print("held", flush=True)
    sys.stdin.readline()
"""


def _other_process_holds(domain_id: int) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(domain_id)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
    return proc


def test_a_domain_held_by_another_process_is_refused_with_its_pid() -> None:
    with claim_free_domain() as probe:
        domain_id = probe.domain_id
    holder = _other_process_holds(domain_id)
    try:
        with pytest.raises(DomainInUseError, match=f"ROS domain {domain_id} .*pid {holder.pid}"):
            DomainClaim(domain_id).acquire()
        free = claim_free_domain(start=domain_id)
        assert free.domain_id != domain_id
        free.release()
    finally:
        holder.communicate("\n", timeout=30)
    with DomainClaim(domain_id) as claim:
        assert claim.active


def test_claims_nest_within_a_process_and_the_outermost_release_unlocks() -> None:
    outer = claim_free_domain()
    with DomainClaim(outer.domain_id) as inner:
        assert inner.active
    holder = subprocess.run([sys.executable, "-c", _HOLD, str(outer.domain_id)], input="\n",
                            capture_output=True, text=True, timeout=60)
    assert "is in use" in holder.stderr
    outer.release()
    assert not outer.active
    assert lock_path(outer.domain_id).exists()
    with DomainClaim(outer.domain_id):
        pass


def test_a_domain_id_out_of_range_is_refused() -> None:
    with pytest.raises(DomainInUseError, match=r"0\.\.232"):
        DomainClaim(300)
