"""The Dask cluster, started in one place for studies and diagnoses: a LocalCluster of single-threaded worker
processes bound to 127.0.0.1 with no dashboard by default, or an existing cluster by address (or Client)."""
from __future__ import annotations

import logging
import shutil
import signal
import threading
from dataclasses import dataclass
from pathlib import Path

try:
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover
    _WorkerPlugin = object


class IgnoreSigint(_WorkerPlugin):
    """Workers of our own cluster ignore SIGINT: Ctrl-C reaches the whole process group, and only the parent should
    react (cancel, write what is finished, close the cluster)."""

    name = "railcrash-ignore-sigint"
    idempotent = True

    def setup(self, worker):
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


class HeartbeatAtCloseFilter(logging.Filter):
    """Drops distributed's "Failed to communicate with scheduler during heartbeat" error once its worker is no longer
    running: a heartbeat in flight when the worker closes fails on the worker's own closing connection pool and
    logs a traceback (a race in distributed, dask/distributed#7192), which a user pressing Ctrl-C would read as a
    crash. While the worker runs (or is paused) the message is kept."""

    MESSAGE = "Failed to communicate with scheduler during heartbeat"
    CLOSING = ("closing", "closing_gracefully", "closed")

    def __init__(self, worker):
        super().__init__()
        self.worker = worker

    def filter(self, record):
        if not record.getMessage().startswith(self.MESSAGE):
            return True
        return getattr(getattr(self.worker, "status", None), "name", "running") not in self.CLOSING


class QuietHeartbeatAtClose(_WorkerPlugin):
    """Installs HeartbeatAtCloseFilter on each worker of our own cluster."""

    name = "railcrash-quiet-heartbeat-at-close"
    idempotent = True

    def setup(self, worker):
        logging.getLogger("distributed.worker").addFilter(HeartbeatAtCloseFilter(worker))


@dataclass
class Cluster:
    """A Client and what was started for it (closed by `close`, or by the context manager)."""
    client: object
    local: object = None          # our LocalCluster, or None
    scratch: Path | None = None   # its scratch space (removed on close)
    owned: bool = True            # whether close() closes the client
    made: tuple = ()              # the scratch space's parents that did not exist before it (deepest first)

    def close(self):
        if self.owned:
            self.client.close()
        if self.local is not None:
            self.local.close()
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)
        for d in self.made:
            try:
                d.rmdir()
            except OSError:
                break

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start_cluster(scheduler=None, workers=2, scratch=None, allowed_failures=None, dashboard=None):
    """A Cluster. scheduler: None starts a LocalCluster of `workers` single-threaded worker processes on 127.0.0.1
    (scheduler, nannies and workers keep their scratch space in `scratch`; without `dashboard`, an address such as
    "127.0.0.1:8787" that needs bokeh, the scheduler's HTTP server takes a random loopback port instead of 8787);
    an address or a distributed.Client uses that cluster as it is (then `workers`, if given, is the number of
    workers to wait for). allowed_failures: worker deaths a task may cause before it fails (own cluster only).
    Closing our own cluster removes its scratch space, and the folders made for it if nothing else was written
    there (a command's --out that failed before writing anything is not left behind empty)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if isinstance(scheduler, Client):
            return Cluster(scheduler, owned=False)
        client = Client(scheduler)
        if workers:
            client.wait_for_workers(workers)
        return Cluster(client)
    scratch = Path(scratch) if scratch is not None else None
    made = tuple(d for d in (scratch.parents if scratch is not None else ()) if not d.exists())
    config = {"temporary-directory": str(scratch)} if scratch is not None else {}
    if allowed_failures is not None:
        config["distributed.scheduler.allowed-failures"] = int(allowed_failures)
    http = ({} if dashboard is not None
            else {"scheduler_kwargs": {"dashboard": False, "dashboard_address": "127.0.0.1:0"}})
    with dask.config.set(config):
        local = LocalCluster(n_workers=max(1, int(workers or 1)), threads_per_worker=1, processes=True,
                             host="127.0.0.1", dashboard_address=dashboard,
                             local_directory=str(scratch) if scratch is not None else None, **http)
    client = Client(local)
    client.register_plugin(IgnoreSigint())
    client.register_plugin(QuietHeartbeatAtClose())
    return Cluster(client, local, scratch, made=made)
