"""The Ray address check stops at Ctrl-C (`executors._check_reachable`). Apart from the other
Ray tests (their `xdist_group` shares one local Ray in one pytest worker): this check needs no
Ray, and a Ray running in the same process is not part of what it tests."""

import time

import pytest

from socialdrive.experiments import executors
from tests.experiments.test_ray_executor import HTTP2_PREFACE, _ctrl_c_when, _silent_server


@pytest.fixture
def http2_not_ray():
    """A server that opens HTTP/2 and then never answers: a gRPC call there ends only at its
    deadline (or by Ctrl-C), however slowly a loaded machine gets to it."""
    yield from _silent_server(HTTP2_PREFACE)


def test_ctrl_c_stops_the_address_check_at_once(http2_not_ray):
    """Ctrl-C once the check's call of Ray's protocol is under way (its second connection):
    the check stops there, not at its 60-s bound. (The server answers HTTP/2's preface, so the
    call cannot end on its own before the bound, even on a machine slow to press Ctrl-C; a
    server that says nothing lets gRPC give up after ~20 s, which a loaded machine reached.)"""
    begun = lambda: len(http2_not_ray.held) >= 2  # noqa: E731  (the TCP connect's, then gRPC's)
    with _ctrl_c_when(begun, "the check's gRPC connection") as pressed, \
            pytest.raises(KeyboardInterrupt):
        executors._check_reachable(http2_not_ray.address, timeout_s=60)
    assert time.monotonic() - pressed["at"] < 10
