"""Ctrl-C for a command under test: start it, wait until it shows it is working, interrupt it."""

from __future__ import annotations

import os
import signal
import subprocess
import time


def interrupt_when_stderr_shows(command: list[str], marker: bytes, settle_s: float = 0.0, timeout_s: float = 60.0) -> tuple[int, bytes]:
    """Run ``command``, send SIGINT once ``marker`` (its progress bar, say) is on stderr and
    ``settle_s`` more has passed; returns ``(returncode, stderr)``. Killed if it outlives the timeouts."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    os.set_blocking(process.stderr.fileno(), False)
    err = b""
    try:
        deadline = time.monotonic() + timeout_s
        while marker not in err and time.monotonic() < deadline:
            err += process.stderr.read() or b""
            time.sleep(0.05)
        time.sleep(settle_s)
        process.send_signal(signal.SIGINT)
        os.set_blocking(process.stderr.fileno(), True)
        err += process.communicate(timeout=timeout_s)[1]
    finally:
        if process.poll() is None:
            process.kill()
    return process.returncode, err
