"""A throwaway PostgreSQL cluster for the fleet tests and benchmarks:
Debian's postgresql (installed if missing), initdb into build/, listening
only on a Unix socket in build/ (no TCP at all), run as the `postgres`
user when we are root (PostgreSQL refuses to run as root), stopped at the
end (also when the test fails: use it as a context manager)."""
import glob
import os
import shutil
import signal
import subprocess
import sys

from server_lib import ROOT


# SIGTERM (a timeout, an impatient user) unwinds like an exception, so that
# the cluster is stopped by Cluster.__exit__
signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))


def pg_bin():
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    if not found:
        subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", "postgresql"],
                       check=True, capture_output=True)
        found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    return os.path.dirname(found[-1])


class Cluster:
    def __init__(self, name, fsync=False):
        self.bin = pg_bin()
        self.dir = os.path.join(ROOT, "build", "pg-%s-%d" % (name, os.getpid()))
        shutil.rmtree(self.dir, ignore_errors=True)
        self.data = os.path.join(self.dir, "data")
        self.sock = os.path.join(self.dir, "sock")
        os.makedirs(self.sock)
        self.root = os.geteuid() == 0
        if self.root:
            subprocess.run(["chown", "-R", "postgres", self.dir], check=True)
        self.fsync = fsync
        self.sh("%s/initdb -D %s -A trust -U cranedyn -E UTF8 --no-sync" % (self.bin, self.data))
        self.start()
        self.url = "postgresql://cranedyn@/postgres?host=%s" % self.sock

    def sh(self, cmd):
        if self.root:
            cmd = ["su", "postgres", "-s", "/bin/sh", "-c", cmd]
        else:
            cmd = ["/bin/sh", "-c", cmd]
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)

    def ctl(self, what, extra=""):
        opts = "-k %s -c listen_addresses='' -c max_connections=200%s" % (
            self.sock, "" if self.fsync else " -c fsync=off")
        self.sh("%s/pg_ctl -D %s -o \"%s\" -l %s/log -w %s %s" % (self.bin, self.data, opts,
                                                                  self.dir, what, extra))

    def start(self):
        self.ctl("start")

    def restart(self):
        self.ctl("restart", "-m fast")

    def stop(self):
        try:
            self.ctl("stop", "-m fast")
        except subprocess.CalledProcessError:
            pass

    def psql(self, sql):
        p = subprocess.run([os.path.join(self.bin, "psql"), "-At", self.url, "-c", sql],
                           capture_output=True, check=True, timeout=60)
        return p.stdout.decode().strip()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
        shutil.rmtree(self.dir, ignore_errors=True)
