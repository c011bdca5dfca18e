import os
import shutil
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def path(*parts):
    """A path under the repository root."""
    return os.path.join(ROOT, *parts)


@pytest.fixture(scope="session")
def swarm_bin():
    """The `swarm` binary the Python results are held to: $SWARM_BIN, else one built in the
    repository's target directory. CI sets SWARM_BIN; a missing binary fails, not skips."""
    candidates = [os.environ.get("SWARM_BIN")] + [
        path("target", profile, "swarm") for profile in ("release", "debug")
    ]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    found = shutil.which("swarm")
    if found:
        return found
    pytest.fail("no swarm binary: build it with `cargo build` or set SWARM_BIN")


def cli(binary, *args):
    """Runs the binary; returns (exit code, stdout, stderr)."""
    done = subprocess.run([binary, *args], capture_output=True, text=True, timeout=600)
    return done.returncode, done.stdout, done.stderr
