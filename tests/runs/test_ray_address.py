"""The Ray address check stops at Ctrl-C (`executors._check_reachable`), in a process of its
own: the pytest worker's own threads and state (the other tests', a local Ray) are not part of
what it tests, and a loaded machine once kept an in-process Ctrl-C from landing within the
check's 60-s bound."""

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.runs.test_ray_executor import _silent_server

#: an HTTP/2 SETTINGS frame (empty): the server preface of an HTTP/2 server that then says nothing
HTTP2_PREFACE = b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"

# the check, then an immediate exit: what is tested is that the check stops at Ctrl-C; the
# interpreter's teardown may wait for gRPC's abandoned call (up to its deadline: `RAY_PROBE_S`,
# 5 s, in the CLI; 60 s here), which a loaded machine made the test wait for
CHECK = ("import os, signal\n"
         # Python's own Ctrl-C, whatever disposition or mask the pytest worker passed on
         "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
         "signal.pthread_sigmask(signal.SIG_UNBLOCK, {{signal.SIGINT}})\n"
         "from socialdrive.runs import executors\n"
         "try:\n"
         "    executors._check_reachable({address!r}, timeout_s=60)\n"
         "    print('returned', flush=True)\n"
         "except KeyboardInterrupt:\n"
         "    print('KeyboardInterrupt', flush=True)\n"
         "    os._exit(130)\n")


@pytest.fixture
def http2_not_ray():
    """A server that opens HTTP/2 and then never answers: a gRPC call there ends only at its
    deadline (or by Ctrl-C), however slowly a loaded machine gets to it."""
    yield from _silent_server(HTTP2_PREFACE)


def test_ctrl_c_stops_the_address_check_at_once(http2_not_ray):
    """Ctrl-C once the check's call of Ray's protocol is under way (its second connection, after
    the TCP probe's): the check stops there with KeyboardInterrupt, not at its 60-s bound."""
    proc = subprocess.Popen([sys.executable, "-c", CHECK.format(address=http2_not_ray.address)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 900  # a guard only: the event below is what it waits for
        while len(http2_not_ray.held) < 2 and proc.poll() is None:
            assert time.monotonic() < deadline, "the check's gRPC connection: not within 900 s"
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        pressed = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        took = time.monotonic() - pressed
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and out.strip() == "KeyboardInterrupt", (out, err)
    assert "not a Ray head" not in err, err  # not the 60-s deadline's refusal
    assert took < 30, took  # seconds at most (a check deaf to Ctrl-C would run to its bound)
