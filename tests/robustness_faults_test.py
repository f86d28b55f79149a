"""Faults (issue 8, acceptance 3): a worker SIGKILLed mid-query and mid-render, a full disk, outputs
never replaced without --force, concurrent runs in one folder. Every run has a timeout: a host that
hangs after a dead rank fails the test instead of blocking the suite."""
import contextlib
import os
import signal
import subprocess
import tempfile
import time

from support import BIN, Checks, metacell, tempdir

TIMEOUT = 240  # seconds for one run on a loaded machine; a hang is far longer
MPI_ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_pml="ob1", OMPI_MCA_btl="self,vader",
               OMPI_MCA_mtl="^ofi,psm2", OMPI_MCA_osc="^ucx")
QUERY = os.path.join(BIN, "metacell-query")
RENDER = os.path.join(BIN, "metacell-render")
NO_SPACE = "No space left on device"


def mpi_command(ranks, program, *args):
    return ["mpirun", "--oversubscribe", "-np", str(ranks), program, *map(str, args)]


def start(command, env=None):
    """Starts a run in its own process group, so a timeout can end all of it."""
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env or MPI_ENV, start_new_session=True)


def finish(proc):
    """Waits for a started run; returns (exit code, stderr). A hang is reported as code -999."""
    try:
        _, err = proc.communicate(timeout=TIMEOUT)
        return proc.returncode, err
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        return -999, "TIMEOUT (the run hung)\n" + err


def run(command, env=None):
    return finish(start(command, env))


def files_in(folder):
    return sorted(os.listdir(folder))


def read(path):
    with open(path, "rb") as f:
        return f.read()


def rank_pid(rank, marker, timeout=TIMEOUT):
    """The pid of MPI rank `rank` of the run whose command line contains `marker`."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                cmdline = read(f"/proc/{pid}/cmdline").split(b"\0")
                if not cmdline[0].endswith((b"metacell-query", b"metacell-render")) or marker.encode() not in cmdline:
                    continue
                if f"OMPI_COMM_WORLD_RANK={rank}".encode() in read(f"/proc/{pid}/environ").split(b"\0"):
                    return int(pid)
            except OSError:
                continue
        time.sleep(0.02)
    return None


def has_open(pid, path):
    with contextlib.suppress(OSError):
        for fd in os.listdir(f"/proc/{pid}/fd"):
            with contextlib.suppress(OSError):
                if os.readlink(f"/proc/{pid}/fd/{fd}") == path:
                    return True
    return False


def wait_for(condition, timeout=TIMEOUT):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


def kill_worker_from_outside(c, what, command, marker, busy):
    """Starts `command`, waits until rank 1 is busy (`busy(pid)`), freezes it (SIGSTOP: from then on
    the host cannot finish, it waits for that rank), checks no output appeared, then SIGKILLs it."""
    proc = start(command)
    pid = rank_pid(1, marker)
    c.check(pid is not None, f"{what}: rank 1 found")
    if pid is None:
        finish(proc)
        return None
    c.check(wait_for(lambda: busy(pid)), f"{what}: rank 1 started work")
    os.kill(pid, signal.SIGSTOP)
    still_running = proc.poll() is None
    c.check(still_running, f"{what}: the run was still going when rank 1 was stopped (make the job bigger)")
    c.check(not os.path.exists(marker), f"{what}: no output while rank 1 is stopped")
    os.kill(pid, signal.SIGKILL)
    code, err = finish(proc)
    c.check(code not in (0, -999), f"{what}: exit code {code} after the SIGKILL (non-zero, no hang)")
    c.check("signal 9" in err or "Killed" in err, f"{what}: the message names the killed rank:\n{err}")
    return code


@contextlib.contextmanager
def small_disk(size="2m"):
    """A tmpfs of `size`, unmounted afterwards; None when mounting is not permitted here."""
    folder = tempfile.mkdtemp(prefix="metacell-full-")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", folder],
                             capture_output=True, text=True).returncode == 0
    try:
        yield folder if mounted else None
    finally:
        if mounted:
            subprocess.run(["umount", folder], check=False)
        os.rmdir(folder)


def fill(folder):
    """Fills the file system of `folder` to the last byte with one file, "filler"."""
    chunk = b"\0" * 65536
    with open(os.path.join(folder, "filler"), "wb", buffering=0) as f:
        with contextlib.suppress(OSError):
            while True:
                f.write(chunk)
    with open(os.path.join(folder, "filler"), "ab", buffering=0) as f:
        with contextlib.suppress(OSError):
            while True:
                f.write(b"\0")


def check_full_disk_failure(c, what, code, err, names, folder, allowed=()):
    c.check(code == 1, f"{what}: exit code {code}, expected 1:\n{err}")
    c.check(NO_SPACE in err, f"{what}: the message says '{NO_SPACE}':\n{err}")
    c.check(any(n in err for n in names), f"{what}: the message names the file ({names}):\n{err}")
    left = [f for f in files_in(folder) if f not in allowed]
    c.check(not left, f"{what}: nothing left in the full folder, found {left}")


def faults_kill(c, tmp, container):
    # Query: rank 1's scratch file exists once it has opened the container and takes jobs.
    out = os.path.join(tmp, "killed.ply")
    isos = ",".join(str(0.2 + 0.05 * k) for k in range(24))
    kill_worker_from_outside(
        c, "query SIGKILL", mpi_command(3, QUERY, container, "--field", "Radius", "--iso", isos, "-o", out), out,
        lambda pid: any(f.startswith(".metacell-query.") and ".rank1." in f for f in files_in(tmp)))
    c.check(not any(f.startswith("killed") for f in files_in(tmp)), "query SIGKILL: no output file")
    c.check(not [f for f in files_in(tmp) if f.startswith(".")], f"query SIGKILL: no scratch left: {files_in(tmp)}")
    # Render: rank 1 has the container open (it reads meta-cells per tile).
    png = os.path.join(tmp, "killed.png")
    kill_worker_from_outside(
        c, "render SIGKILL",
        mpi_command(3, RENDER, container, "--field", "Radius", "--size", "160x160", "--tiles", "16x16", "-o", png),
        png, lambda pid: has_open(pid, container))
    c.check(not any(f.startswith("killed.png") for f in files_in(tmp)), f"render SIGKILL: no PNG, no partial: {files_in(tmp)}")
    # The hidden fault of both drivers: worker rank 1 kills itself or throws after its first job/tile.
    for fault in ("kill", "throw"):
        for program, name in ((RENDER, "fault.png"), (QUERY, "fault.ply")):
            target = os.path.join(tmp, name)
            extra = ("--iso", "0.5") if program == QUERY else ("--size", "48x48", "--tiles", "4x4")
            code, err = run(mpi_command(3, program, container, "--field", "Radius", *extra, "-o", target,
                                        "--test-worker-fault", fault))
            what = f"{os.path.basename(program)} --test-worker-fault {fault}"
            c.check(code not in (0, -999), f"{what}: exit code {code}")
            c.check(("injected fault" in err) if fault == "throw" else ("signal 9" in err or "Killed" in err),
                    f"{what}: message:\n{err}")
            c.check(not os.path.exists(target), f"{what}: no output")
            c.check(not [f for f in files_in(tmp) if f.startswith(".") or "partial" in f], f"{what}: no leftovers: {files_in(tmp)}")


def faults_full_disk(c, tmp, container):
    with small_disk() as disk:
        if disk is None:
            print("SKIPPED: full-disk cases: mounting a tmpfs is not permitted here")
            return
        # Ingest: the container (2.7 MB) does not fit in 2 MB; scratch elsewhere, then scratch on it too.
        out = os.path.join(disk, "big.hdf")
        proc = metacell("ingest", "synthetic:40", "-o", out, "--scratch", tmp, check=False)
        check_full_disk_failure(c, "ingest, output on a full disk", proc.returncode, proc.stderr, ["big.hdf"], disk)
        proc = metacell("ingest", "synthetic:40", "-o", out, "--scratch", disk, check=False)
        check_full_disk_failure(c, "ingest, output and scratch on a full disk", proc.returncode, proc.stderr, [disk], disk)
        proc = metacell("ingest", "synthetic:40", "-o", os.path.join(tmp, "never.hdf"), "--scratch", disk, "--memory", "16",
                        check=False)
        check_full_disk_failure(c, "ingest, scratch on a full disk", proc.returncode, proc.stderr, [disk], disk)
        c.check(not os.path.exists(os.path.join(tmp, "never.hdf")), "ingest, scratch on a full disk: no output")
        c.check(not [f for f in files_in(tmp) if f.startswith(".")], f"ingest: no temporary files beside the output: {files_in(tmp)}")
        fill(disk)
        # Query: the output on the full disk (scratch elsewhere), one and two ranks, PLY and VTP;
        # then scratch on the full disk.
        for ranks, name in ((1, "iso.ply"), (2, "iso.vtp"), (2, "multi.ply")):
            iso = "0.5,0.7" if name == "multi.ply" else "0.6"
            code, err = run(mpi_command(ranks, QUERY, container, "--field", "Radius", "--iso", iso,
                                        "-o", os.path.join(disk, name), "--scratch", tmp))
            check_full_disk_failure(c, f"query -np {ranks} -o {name} on a full disk", code, err, [name.split(".")[0]],
                                    disk, allowed=["filler"])
        code, err = run(mpi_command(2, QUERY, container, "--field", "Radius", "--iso", "0.6", "-o", os.path.join(disk, "s.ply")))
        check_full_disk_failure(c, "query, scratch on a full disk", code, err, [".pieces"], disk, allowed=["filler"])
        # Render: PNG and PFM, serial and with a host and a worker.
        for ranks, option, name in ((1, "-o", "r.png"), (2, "-o", "r.png"), (1, "--float", "r.pfm"), (2, "--float", "r.pfm")):
            code, err = run(mpi_command(ranks, RENDER, container, "--field", "Radius", "--size", "40x40", option,
                                        os.path.join(disk, name)))
            check_full_disk_failure(c, f"render -np {ranks} {option} on a full disk", code, err, [name], disk,
                                    allowed=["filler"])
        code, err = run(mpi_command(1, RENDER, container, "--field", "Radius", "--size", "40x40", "-o",
                                    os.path.join(tmp, "ok.png"), "--stats", os.path.join(disk, "stats.json")))
        c.check(code != 0 and "stats.json" in err, f"render --stats on a full disk fails naming it:\n{err}")
        c.check(files_in(disk) == ["filler"], f"render --stats on a full disk: nothing left: {files_in(disk)}")


def faults_force(c, tmp, container):
    """Existing outputs the other tests do not cover: render --float, query .vtp and one of several."""
    def guarded(name):
        path = os.path.join(tmp, name)
        with open(path, "w") as f:
            f.write("precious")
        return path

    pfm = guarded("kept.pfm")
    code, err = run(mpi_command(1, RENDER, container, "--size", "16x16", "--float", pfm))
    c.check(code == 3 and "--force" in err and read(pfm) == b"precious", f"render --float keeps an existing PFM:\n{err}")
    png_beside = os.path.join(tmp, "fresh.png")
    code, err = run(mpi_command(2, RENDER, container, "--size", "16x16", "-o", png_beside, "--float", pfm))
    c.check(code == 3 and not os.path.exists(png_beside), "render: the PNG is not written when the PFM exists")
    vtp = guarded("kept.vtp")
    code, err = run(mpi_command(2, QUERY, container, "--iso", "0.5", "-o", vtp))
    c.check(code == 2 and "--force" in err and read(vtp) == b"precious", f"query keeps an existing .vtp:\n{err}")
    second = guarded("multi_1.ply")
    code, err = run(mpi_command(2, QUERY, container, "--iso", "0.5,0.7,0.9", "-o", os.path.join(tmp, "multi.ply")))
    c.check(code == 2 and "multi_1.ply" in err and read(second) == b"precious", f"query keeps OUT_1 of several:\n{err}")
    c.check(not os.path.exists(os.path.join(tmp, "multi_0.ply")) and not os.path.exists(os.path.join(tmp, "multi_2.ply")),
            "query writes none of several outputs when one exists")
    code, err = run(mpi_command(2, QUERY, container, "--iso", "0.5,0.7,0.9", "-o", os.path.join(tmp, "multi.ply"), "--force"))
    c.check(code == 0 and read(second) != b"precious", f"query --force replaces them:\n{err}")


def concurrent(commands, env=None):
    procs = [start(cmd, env) for cmd in commands]
    return [finish(p) for p in procs]


def faults_concurrent(c, tmp, container):
    env = dict(MPI_ENV, SOURCE_DATE_EPOCH="1700000000")
    alone, together = os.path.join(tmp, "alone"), os.path.join(tmp, "together")
    os.makedirs(alone)
    os.makedirs(together)
    ingest = os.path.join(BIN, "metacell")

    def runs(folder):
        scratch = os.path.join(folder, "scratch")
        os.makedirs(scratch, exist_ok=True)
        return [
            [ingest, "ingest", "synthetic:18", "-o", os.path.join(folder, "a.hdf"), "--scratch", scratch, "--memory", "16"],
            [ingest, "ingest", "synthetic:21", "-o", os.path.join(folder, "b.hdf"), "--scratch", scratch, "--memory", "16",
             "--metacell-size", "700"],
            mpi_command(2, QUERY, container, "--field", "Radius", "--iso", "0.5", "-o", os.path.join(folder, "q1.ply")),
            mpi_command(2, QUERY, container, "--field", "Wave", "--iso", "0.1,0.3", "-o", os.path.join(folder, "q2.vtp")),
            mpi_command(2, RENDER, container, "--field", "Radius", "--size", "32x32", "--tiles", "4x4",
                        "-o", os.path.join(folder, "r1.png")),
            mpi_command(2, RENDER, container, "--field", "Wave", "--tf", "cool-warm-ramp", "--size", "32x32",
                        "--tiles", "4x4", "--azimuth", "40", "--float", os.path.join(folder, "r2.pfm")),
        ]

    for cmd in runs(alone):
        code, err = run(cmd, env)
        c.check(code == 0, f"alone: {' '.join(cmd)}:\n{err}")
    results = concurrent(runs(together), env)
    for cmd, (code, err) in zip(runs(together), results):
        c.check(code == 0, f"together: {' '.join(cmd)}:\n{err}")
    outputs = ["a.hdf", "b.hdf", "q1.ply", "q2_0.vtp", "q2_1.vtp", "r1.png", "r2.pfm"]
    for name in outputs:
        a, b = os.path.join(alone, name), os.path.join(together, name)
        same = os.path.exists(a) and os.path.exists(b) and read(a) == read(b)
        c.check(same, f"concurrent run: {name} equals the same run done alone, byte for byte")
    c.check(files_in(together) == sorted(outputs + ["scratch"]), f"concurrent runs: nothing else left: {files_in(together)}")
    c.check(files_in(os.path.join(together, "scratch")) == [], "concurrent ingests: the shared scratch folder is empty")


def main():
    c = Checks()
    with tempdir() as tmp:
        container = os.path.join(tmp, "grid.hdf")
        metacell("ingest", "synthetic:24", "-o", container, "--metacell-size", "300")
        for name, case in (("kill", faults_kill), ("full disk", faults_full_disk), ("force", faults_force),
                           ("concurrent", faults_concurrent)):
            folder = os.path.join(tmp, name.replace(" ", "_"))
            os.makedirs(folder)
            started = time.time()
            case(c, folder, container)
            print(f"{name}: {time.time() - started:.1f} s")
    c.finish()


if __name__ == "__main__":
    main()
