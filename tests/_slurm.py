"""A one-node Slurm cluster for the tests, started by hand in a temporary directory.

Debian's packages (``slurmctld slurmd slurm-client slurmdbd munge mariadb-server``; ``.ci/run``
installs them) with every daemon in the foreground as a child of the test session, no systemd:

* MariaDB (as ``mysql``), on 127.0.0.1 and a free port: slurmdbd's database;
* ``munged`` (as ``munge``) with a fresh key: Slurm's authentication;
* ``slurmdbd``: accounting, which ``sacct`` (and so submitit's job watcher) reads;
* ``slurmctld`` and ``slurmd``: one node with this host's cores and its memory less
  :data:`MEMORY_HEADROOM_MB`, one partition :data:`PARTITION`. ``ProctrackType=proctrack/linuxproc``
  and ``TaskPlugin=task/none``: slurmd tracks only the processes of its own jobs (no cgroups), so
  whatever else runs on the machine is left alone.

Clients find the cluster through ``SLURM_CONF`` (:attr:`SlurmCluster.env`). All state (configs,
logs, spool, database) lives in one directory that :meth:`SlurmCluster.stop` removes after
stopping the daemons it started, and only those.

By hand: ``python tests/_slurm.py`` starts one and prints its ``SLURM_CONF``; Ctrl-C stops it.
"""

from __future__ import annotations

import contextlib
import os
import pwd
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

PARTITION = "test"
CLUSTER = "torchrl-select-test"
MEMORY_HEADROOM_MB = 4096  # RealMemory = the machine's less this: other work keeps its memory
DAEMONS = ("mariadbd", "mariadb-install-db", "munged", "slurmdbd", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "srun", "sinfo", "squeue", "sacct", "sacctmgr", "scontrol", "scancel")
PACKAGES = "slurmctld slurmd slurm-client slurmdbd munge mariadb-server"
#: Lines for the test session's terminal summary (tests/conftest.py prints them).
REPORT: list[str] = []


class SlurmUnavailable(RuntimeError):
    """Why the cluster cannot run here (the tests skip with this message)."""


def missing_requirements() -> str | None:
    """Why a cluster cannot be started on this machine, or ``None`` if it can be tried."""
    if os.geteuid() != 0:
        return "the Slurm test cluster needs root (its daemons run as root, munge and mysql)"
    missing = [p for p in (*DAEMONS, *CLIENTS) if shutil.which(p, path=_PATH) is None]
    if missing:
        return f"not installed: {', '.join(missing)} (apt-get install {PACKAGES}; .ci/run does)"
    for user in ("munge", "mysql"):
        try:
            pwd.getpwnam(user)
        except KeyError:
            return f"no '{user}' user (created by the munge / mariadb-server packages)"
    return None


_PATH = os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/sbin"])


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _memory_mb() -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) // 1024
    raise SlurmUnavailable("cannot read MemTotal from /proc/meminfo")


class SlurmCluster:
    """MariaDB, munged, slurmdbd, slurmctld and slurmd for this host, in ``root``.

    Args:
        root: an empty directory for the cluster's state; made world-traversable (munge and
            mysql must reach their parts of it).
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.root.chmod(0o755)
        self.node = socket.gethostname().split(".")[0]
        self.cpus = os.cpu_count() or 1
        self.memory_mb = max(_memory_mb() - MEMORY_HEADROOM_MB, 1024)
        self.ports = {k: _free_port() for k in ("mysql", "dbd", "ctld", "slurmd")}
        self.etc = self.root / "etc"
        self.log = self.root / "log"
        self.munge_socket = self.root / "munge" / "munge.socket"
        self.mysql_socket = self.root / "mysql" / "mysql.sock"  # mysql writes only there
        self.env = {**os.environ, "PATH": _PATH, "SLURM_CONF": str(self.etc / "slurm.conf")}
        self._procs: dict[str, subprocess.Popen] = {}

    # ------------------------------------------------------------------ lifecycle

    def start(self, timeout: float = 120.0) -> None:
        """Writes the configs and starts the daemons; returns when the node is idle and
        ``sacct`` answers. Raises :class:`SlurmUnavailable` (daemons stopped) otherwise."""
        deadline = time.monotonic() + timeout
        for sub in ("etc", "log", "state", "spool", "run"):
            (self.root / sub).mkdir()
        try:
            self._start_mariadb(deadline)
            self._start_munge(deadline)
            self._write_slurm_conf()
            self._spawn("slurmdbd", ["slurmdbd", "-D"])
            self._wait("slurmdbd", deadline, ["sacctmgr", "-n", "list", "cluster"])
            self.client("sacctmgr", "-i", "add", "cluster", CLUSTER, check=False)
            self._spawn("slurmctld", ["slurmctld", "-D", "-i"])
            self._wait("slurmctld", deadline, ["scontrol", "ping"], ok="UP")
            self._spawn("slurmd", ["slurmd", "-D", "-N", self.node])
            self._wait("slurmd", deadline, ["sinfo", "-h", "-N", "-o", "%t"], ok="idle")
            self._wait("accounting", deadline, ["sacct", "-n", "-X"])
        except BaseException:
            self.stop(remove=False)
            raise

    def stop(self, *, remove: bool = True) -> None:
        """Cancels the cluster's jobs, stops the daemons started here, removes ``root``."""
        if self._procs.get("slurmctld") and self._procs["slurmctld"].poll() is None:
            self.client("scancel", "--signal=KILL", "--full", "--user=root", check=False)
            end = time.monotonic() + 30
            while time.monotonic() < end and self.client("squeue", "-h", check=False).strip():
                time.sleep(0.5)
        for name in reversed(list(self._procs)):  # the reverse of the start order
            proc = self._procs.pop(name)
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        if remove:
            shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> SlurmCluster:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ------------------------------------------------------------------ clients

    def client(self, *cmd: str, check: bool = True, timeout: float = 60) -> str:
        """Runs a Slurm client command against this cluster; returns its stdout."""
        out = subprocess.run(
            cmd, env=self.env, capture_output=True, text=True, timeout=timeout, check=False
        )
        if check and out.returncode != 0:
            raise subprocess.CalledProcessError(out.returncode, cmd, out.stdout, out.stderr)
        return out.stdout

    def logs(self, lines: int = 30) -> str:
        """The last ``lines`` of every daemon's log, for a failure message."""
        parts = []
        own = [self.mysql_socket.parent / "mariadb.log", self.munge_socket.parent / "munged.log"]
        for path in [*sorted(self.log.iterdir()), *own]:
            if not path.is_file():
                continue
            tail = path.read_text(errors="replace").splitlines()[-lines:]
            parts.append(f"--- {path.name}\n" + "\n".join(tail))
        return "\n".join(parts)

    # ------------------------------------------------------------------ daemons

    def _spawn(self, name: str, cmd: list[str], **kwargs) -> None:
        out = (self.log / f"{name}.out").open("ab")
        self._procs[name] = subprocess.Popen(
            cmd,
            env=self.env,
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # Ctrl-C in the terminal reaches the tests, not the daemons
            **kwargs,
        )

    def _wait(self, name: str, deadline: float, probe: list[str], ok: str = "") -> None:
        while True:
            proc = self._procs.get(name)
            if proc is not None and proc.poll() is not None:
                raise SlurmUnavailable(f"{name} exited ({proc.returncode}):\n{self.logs()}")
            try:
                out = subprocess.run(
                    probe, env=self.env, capture_output=True, text=True, timeout=20
                )
                if out.returncode == 0 and ok in out.stdout:
                    return
            except subprocess.TimeoutExpired:
                pass
            if time.monotonic() > deadline:
                raise SlurmUnavailable(f"{name} did not come up in time:\n{self.logs()}")
            time.sleep(0.5)

    def _start_mariadb(self, deadline: float) -> None:
        home = self.mysql_socket.parent
        data = home / "data"
        for path in (home, data):
            path.mkdir()
            shutil.chown(path, "mysql", "mysql")
        options = [
            "--no-defaults",
            f"--datadir={data}",
            "--user=mysql",
            "--innodb-buffer-pool-size=64M",
            "--innodb-log-file-size=16M",
        ]
        install = subprocess.run(
            ["mariadb-install-db", *options, "--auth-root-authentication-method=socket",
             "--skip-test-db"],
            env=self.env, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        if install.returncode != 0:
            raise SlurmUnavailable(f"mariadb-install-db failed:\n{install.stderr[-2000:]}")
        self._spawn(
            "mariadbd",
            [
                "mariadbd",
                *options,
                f"--socket={self.mysql_socket}",
                f"--port={self.ports['mysql']}",
                "--bind-address=127.0.0.1",
                "--skip-name-resolve",
                f"--pid-file={home / 'mariadb.pid'}",
                f"--log-error={home / 'mariadb.log'}",
            ],
        )
        sql = ["mariadb", "--no-defaults", f"--socket={self.mysql_socket}", "-u", "root"]
        self._wait("mariadbd", deadline, [*sql, "-e", "SELECT 1"])
        self.db_password = os.urandom(12).hex()
        grant = (
            f"CREATE USER 'slurm'@'127.0.0.1' IDENTIFIED BY '{self.db_password}'; "
            "GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"
        )
        subprocess.run([*sql, "-e", grant], env=self.env, check=True, capture_output=True)

    def _start_munge(self, deadline: float) -> None:
        home = self.munge_socket.parent
        home.mkdir()
        home.chmod(0o755)  # munged: the socket's directory must be reachable by all
        key = home / "munge.key"
        key.write_bytes(os.urandom(128))
        key.chmod(0o600)
        for path in (home, key):
            shutil.chown(path, "munge", "munge")
        self._spawn(
            "munged",
            [
                "munged",
                "--foreground",
                f"--key-file={key}",
                f"--socket={self.munge_socket}",
                f"--pid-file={home / 'munged.pid'}",
                f"--log-file={home / 'munged.log'}",
                f"--seed-file={home / 'munged.seed'}",
            ],
            user="munge",
            group="munge",
            extra_groups=[],
        )
        self._wait("munged", deadline, ["munge", "-n", f"--socket={self.munge_socket}"])

    def _write_slurm_conf(self) -> None:
        # cred_expire: a requeued job waits this long before it may start again (default 120 s)
        auth = f"AuthType=auth/munge\nAuthInfo=socket={self.munge_socket},cred_expire=10\n"
        dbd = (
            auth
            + f"DbdHost=localhost\nDbdAddr=127.0.0.1\nDbdPort={self.ports['dbd']}\n"
            + "SlurmUser=root\n"
            + f"LogFile={self.log / 'slurmdbd.log'}\nPidFile={self.root / 'run' / 'slurmdbd.pid'}\n"
            + "StorageType=accounting_storage/mysql\nStorageHost=127.0.0.1\n"
            + f"StoragePort={self.ports['mysql']}\nStorageUser=slurm\n"
            + f"StoragePass={self.db_password}\nStorageLoc=slurm_acct_db\n"
        )
        path = self.etc / "slurmdbd.conf"
        path.write_text(dbd)
        path.chmod(0o600)  # slurmdbd refuses a readable one (it holds the password)
        spool = self.root / "spool"
        conf = (
            f"ClusterName={CLUSTER}\nSlurmctldHost={self.node}(127.0.0.1)\n"
            + f"SlurmctldPort={self.ports['ctld']}\nSlurmdPort={self.ports['slurmd']}\n"
            + "SlurmUser=root\nSlurmdUser=root\n"
            + auth
            + f"StateSaveLocation={self.root / 'state'}\nSlurmdSpoolDir={spool}\n"
            + f"SlurmctldPidFile={self.root / 'run' / 'slurmctld.pid'}\n"
            + f"SlurmdPidFile={self.root / 'run' / 'slurmd.pid'}\n"
            + f"SlurmctldLogFile={self.log / 'slurmctld.log'}\n"
            + f"SlurmdLogFile={self.log / 'slurmd.log'}\n"
            + f"PlugStackConfig={self.etc / 'plugstack.conf'}\n"
            + "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
            + "JobAcctGatherType=jobacct_gather/none\nMpiDefault=none\n"
            + "AccountingStorageType=accounting_storage/slurmdbd\n"
            + f"AccountingStorageHost=localhost\nAccountingStoragePort={self.ports['dbd']}\n"
            + f"AccountingStoragePass={self.munge_socket}\n"  # munge socket of slurmdbd's auth
            + "JobCompType=jobcomp/none\n"
            + "SchedulerType=sched/backfill\nSelectType=select/cons_tres\n"
            # the scheduler looks at pending jobs every 2 s, not 60 / 30 (a requeued job waits less)
            + "SchedulerParameters=sched_interval=2,bf_interval=2\n"
            + "SelectTypeParameters=CR_Core_Memory\nDefMemPerCPU=1024\n"
            + "ReturnToService=2\nKillWait=30\nMinJobAge=600\nInactiveLimit=0\nWaittime=0\n"
            + f"NodeName={self.node} NodeAddr=127.0.0.1 CPUs={self.cpus} "
            + f"RealMemory={self.memory_mb} State=UNKNOWN\n"
            + f"PartitionName={PARTITION} Nodes={self.node} Default=YES MaxTime=INFINITE "
            + "State=UP\n"
        )
        (self.etc / "slurm.conf").write_text(conf)
        (self.etc / "plugstack.conf").write_text("")


PREFIX = "torchrl-select-slurm-"  #: the clusters' directories: /tmp/torchrl-select-slurm-*
OWNER = "owner.pid"  #: in a cluster's directory: the process (the test session) it serves


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _daemons_of(root: Path) -> list[int]:
    """The processes started for the cluster in ``root``: their environment names its conf."""
    mark = f"SLURM_CONF={root / 'etc' / 'slurm.conf'}".encode()
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if mark in (proc / "environ").read_bytes().split(b"\0"):
                pids.append(int(proc.name))
        except OSError:  # gone, or not ours to read
            continue
    return pids


def sweep_stale_clusters(tmp: str | Path = "/tmp") -> list[Path]:
    """Stops the daemons of every test cluster whose session has ended, and removes its
    directory; returns the directories swept.

    A test session stopped hard (SIGKILL, a second Ctrl-C during teardown) never reaches
    :meth:`SlurmCluster.stop`: its daemons keep running. A cluster belongs to the process
    named in its ``owner.pid``; one whose owner is gone (or that has no owner file) is stale.
    Only processes whose environment names that cluster's ``slurm.conf`` are signalled.
    """
    swept = []
    for root in sorted(Path(tmp).glob(f"{PREFIX}*")):
        owner = root / OWNER
        try:
            pid = int(owner.read_text())
        except (OSError, ValueError):
            pid = None
        if pid is not None and _alive(pid):
            continue  # a running session's cluster
        for sig in (signal.SIGTERM, signal.SIGKILL):
            daemons = _daemons_of(root)
            for daemon in daemons:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(daemon, sig)
            end = time.monotonic() + 10
            while daemons and _daemons_of(root) and time.monotonic() < end:
                time.sleep(0.2)
        shutil.rmtree(root, ignore_errors=True)
        swept.append(root)
    return swept


def start_cluster(root: str | Path | None = None) -> SlurmCluster:
    """A started :class:`SlurmCluster` in ``root`` (default: a new directory under /tmp);
    raises :class:`SlurmUnavailable` saying why when it cannot run here.

    Clusters left running by a test session that ended without stopping them are stopped
    first (:func:`sweep_stale_clusters`).
    """
    reason = missing_requirements()
    if reason:
        raise SlurmUnavailable(reason)
    for stale in sweep_stale_clusters():
        REPORT.append(f"stopped the stale test cluster {stale}")
    cluster = SlurmCluster(root or tempfile.mkdtemp(prefix=PREFIX, dir="/tmp"))
    (cluster.root / OWNER).write_text(f"{os.getpid()}\n")
    try:
        cluster.start()
    except BaseException:
        shutil.rmtree(cluster.root, ignore_errors=True)
        raise
    return cluster


if __name__ == "__main__":
    cluster = start_cluster()
    print(cluster.client("sinfo"), f"export SLURM_CONF={cluster.env['SLURM_CONF']}", sep="\n")
    try:
        signal.pause()
    except KeyboardInterrupt:
        pass
    finally:
        cluster.stop()
