"""Shared helpers for the Python tests: paths, running metacell, making containers."""
import json
import os
import subprocess
import tempfile

BIN = os.environ.get("METACELL_BIN", os.path.join(os.path.dirname(__file__), "..", "build"))
SHARED = os.environ.get("METACELL_SHARED_DATA", os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data"))


# ASan's shadow memory and quarantine inflate resident memory several times: memory bounds are
# checked in the plain build only (the sanitizer build still runs everything else).
SANITIZED = os.environ.get("METACELL_SANITIZED", "0") == "1"


def metacell(*args, check=True):
    """Runs the metacell command; returns the CompletedProcess."""
    proc = subprocess.run([os.path.join(BIN, "metacell"), *map(str, args)], capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"metacell {' '.join(map(str, args))} failed ({proc.returncode}):\n{proc.stderr}")
    return proc


def make_container(tmp, source="synthetic:20", name="c.hdf", size=500, extra=()):
    out = os.path.join(tmp, name)
    metacell("ingest", source, "-o", out, "--metacell-size", str(size), *extra)
    return out


def info(path):
    return json.loads(metacell("info", "--json", path).stdout)


def tempdir():
    return tempfile.TemporaryDirectory(prefix="metacell-py-")


class Checks:
    """Minimal assertion counter so each script prints a plain 'N passed, N failed' line."""

    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, ok, what):
        if ok:
            self.passed += 1
        else:
            self.failed += 1
            print("FAIL:", what)

    def finish(self):
        print(f"{self.passed} passed, {self.failed} failed")
        raise SystemExit(0 if self.failed == 0 and self.passed > 0 else 1)
