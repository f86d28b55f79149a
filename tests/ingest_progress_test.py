"""The ingest progress bar: drawn on stderr only when stderr is a terminal (a pseudo-terminal here),
with the phase name, percent and elapsed time, on one line that is erased before the report or an
error message; a piped stderr gets no bar at all."""
import os
import pty
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from support import BIN, SHARED, Checks, tempdir  # noqa: E402

ERASE = b"\r\x1b[2K"


def run_on_terminal(args):
    """Runs metacell with stderr on a pseudo-terminal; returns (exit code, stdout, terminal bytes)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([os.path.join(BIN, "metacell"), *args], stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO: every writer of the terminal has closed it
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    stdout = proc.stdout.read()
    proc.wait()
    return proc.returncode, stdout, seen


def main():
    c = Checks()
    with tempdir() as tmp:
        args = ["ingest", "synthetic:40", "-o", os.path.join(tmp, "tty.hdf")]
        rc, stdout, seen = run_on_terminal(args)
        c.check(rc == 0, f"ingest on a terminal exits 0 (got {rc})")
        # Every drawing erases the line, then "PHASE [###...] NN%  S.S s".
        frames = seen.split(ERASE)
        c.check(frames[0] == b"" and frames[-1] == b"", f"each frame starts by erasing the line: {seen[:120]!r}")
        parsed = [re.fullmatch(rb"(\w+) \[([#.]+)\] +(\d+)%  (\d+\.\d) s", f) for f in frames[1:-1]]
        c.check(len(parsed) >= 2 and all(parsed), f"every frame shows phase, bar, percent, time: {frames[:6]!r}")
        parsed = [m for m in parsed if m]
        convert = [int(m.group(3)) for m in parsed if m.group(1) == b"convert"]
        c.check(convert == sorted(convert) and convert[:1] == [0] and convert[-1:] == [100],
                f"the convert phase climbs from 0 to 100 %: {convert}")
        c.check(all(abs(m.group(2).count(b"#") - int(m.group(3)) / 100 * len(m.group(2))) <= 1 for m in parsed),
                "the bar's fill matches the percent")
        seconds = [float(m.group(4)) for m in parsed]
        c.check(seconds == sorted(seconds), f"elapsed time never goes back: {seconds}")
        c.check(seen.endswith(ERASE), f"the bar is erased at the end: {seen[-40:]!r}")
        c.check(b"\n" not in seen, "the bar stays on one line")
        c.check(b"wrote" in stdout and b"\r" not in stdout and b"\x1b" not in stdout, "the report on stdout is plain")

        # The same ingest piped: not one byte on stderr.
        piped = subprocess.run([os.path.join(BIN, "metacell"), "ingest", "synthetic:40", "-o", os.path.join(tmp, "pipe.hdf")],
                               capture_output=True)
        c.check(piped.returncode == 0 and piped.stderr == b"", f"piped stderr is empty: {piped.stderr[:200]!r}")

        # An error on a terminal: the bar is erased before the message, which ends the output.
        rc, _, seen = run_on_terminal(["ingest", os.path.join(SHARED, "cow.obj"), "-o", os.path.join(tmp, "cow.hdf")])
        message = b"metacell ingest: error: "
        c.check(rc == 1 and message in seen, f"the error reaches the terminal: {seen[-300:]!r}")
        head, _, tail = seen.partition(message)
        c.check(head.endswith(ERASE) and ERASE not in tail, f"the bar is erased before the error: {seen[:200]!r}")
        c.check(not os.path.exists(os.path.join(tmp, "cow.hdf")), "no output after the error")
    c.finish()


if __name__ == "__main__":
    main()
