"""Out-of-core ingest (issue 4): the memory bound, byte-identical output whatever the budget, and
what a SIGKILL leaves behind (nothing, once the next run has started)."""
import filecmp
import json
import os
import random
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from support import BIN, SANITIZED, SHARED, Checks, metacell, tempdir  # noqa: E402

BLUNTFIN = [os.path.join(SHARED, "bluntfinxyz.bin"), os.path.join(SHARED, "bluntfinq.bin")]
MIB = 1 << 20


def ingest_b1(out, memory, extra=()):
    """B1 (Blunt Fin refined once, 1.5M tets, all 8 fields) under `memory` MB; returns (report, max RSS kB)."""
    cmd = ["/usr/bin/time", "-v", os.path.join(BIN, "metacell"), "ingest", *BLUNTFIN, "--refine", "1",
           "--memory", str(memory), "-o", out, "--json", *extra]
    env = dict(os.environ, SOURCE_DATE_EPOCH="1765584000")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise AssertionError(f"ingest failed ({proc.returncode}):\n{proc.stderr}")
    rss_kb = next(int(line.split(":")[1]) for line in proc.stderr.splitlines() if "Maximum resident set size" in line)
    return json.loads(proc.stdout), rss_kb


def leftovers(folder):
    return [n for n in os.listdir(folder) if n.startswith(".")]


def main():
    c = Checks()
    with tempdir() as tmp:
        small, large = os.path.join(tmp, "b1_m32.hdf"), os.path.join(tmp, "b1_m2048.hdf")
        report, rss_kb = ingest_b1(small, 32)
        print(f"B1 --memory 32: peak RSS {rss_kb / 1024:.1f} MiB (time -v), self-reported "
              f"{report['memory']['peak_rss_bytes'] / MIB:.1f} MiB, {report['memory']['sort_runs']} sort runs, "
              f"{report['metacells']} meta-cells, duplication {report['duplication_ratio']:.3f}")
        c.check(report["tets_final"] == 1498544, f"B1 tets {report['tets_final']}")
        c.check(SANITIZED or rss_kb * 1024 < (32 + 64) * MIB, f"peak RSS {rss_kb} kB over 32 MB + 64 MB")
        c.check(report["memory"]["sort_runs"] > 1, "the small budget really spilled sort runs")
        c.check(metacell("verify", small).returncode == 0, "verify B1 --memory 32")
        c.check(leftovers(tmp) == [], f"scratch left behind: {leftovers(tmp)}")

        report_large, _ = ingest_b1(large, 2048)
        c.check(report_large["memory"]["sort_runs"] <= 1, "the large budget sorted in memory")
        c.check(filecmp.cmp(small, large, shallow=False), "containers from --memory 32 and 2048 differ")

        # SIGKILL at a random moment of a B1 ingest: no output; the next run removes the leftovers.
        seed = int(os.environ.get("METACELL_KILL_SEED", str(random.randrange(1 << 30))))
        rng = random.Random(seed)
        killed = os.path.join(tmp, "killed")
        os.mkdir(killed)
        out = os.path.join(killed, "b1.hdf")
        for attempt in range(3):
            delay = rng.uniform(0.3, 8.0)  # B1 takes ~5-10 s: the kill lands in any phase
            proc = subprocess.Popen([os.path.join(BIN, "metacell"), "ingest", *BLUNTFIN, "--refine", "1",
                                     "--memory", "32", "-o", out], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(delay)
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            print(f"seed {seed}: SIGKILL after {delay:.2f} s, left: {os.listdir(killed)}")
            c.check(not os.path.exists(out) or proc.returncode == 0, f"seed {seed}: killed ingest left {out}")
            if os.path.exists(out):
                os.remove(out)  # it finished before the signal: nothing to test this round
        metacell("ingest", "synthetic:8", "-o", out)
        c.check(sorted(os.listdir(killed)) == ["b1.hdf"], f"seed {seed}: after the next run: {os.listdir(killed)}")
    c.finish()


if __name__ == "__main__":
    main()
