"""Ends the suite without CPython's finalization.

The OSP case loads a pythonfmu slave (SetPointSource.fmu), whose exported library runs
Python code inside this same interpreter through libcosim. Tearing the interpreter down
with those native libraries still loaded is not something either library supports: once
in a CI run, after every test had passed and pytest had printed its summary, the process
aborted in finalization with glibc's "corrupted double-linked list" (not reproduced in 16
reruns). The tests' outcome is decided before that point, so the suite exits with
pytest's own status, flushed, and skips the finalization.
"""

import os
import sys

import pytest

_status = {"code": None}


def pytest_sessionfinish(session, exitstatus):
    _status["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    code = _status["code"]
    if code is None:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
