"""The one Dask cluster starter (cluster.start_cluster) on a real LocalCluster: every socket it listens on is on
127.0.0.1 (scheduler, nannies, workers, the scheduler's HTTP server), none on the dashboard's 8787; its workers are
single-threaded processes that run tasks; closing it stops them and removes its scratch space."""
import os

import psutil
import pytest

from drake_railcrash.cluster import start_cluster

pytestmark = pytest.mark.slow


def _listening(pids):
    out = []
    for pid in pids:
        try:
            out += [c.laddr for c in psutil.Process(pid).net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        except psutil.NoSuchProcess:
            pass
    return out


def _has_heartbeat_filter():
    import logging

    from drake_railcrash.cluster import HeartbeatAtCloseFilter
    return any(isinstance(f, HeartbeatAtCloseFilter) for f in logging.getLogger("distributed.worker").filters)


def test_local_cluster_is_loopback_only_and_closes_clean(tmp_path):
    scratch = tmp_path / "scratch"
    cluster = start_cluster(None, 2, scratch)
    try:
        client = cluster.client
        info = client.scheduler_info()
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert len(info["workers"]) == 2
        assert {w.split("://")[1].split(":")[0] for w in info["workers"]} == {"127.0.0.1"}
        assert all(w["nthreads"] == 1 for w in info["workers"].values())
        pids = client.run(os.getpid)
        assert len(set(pids.values()) | {os.getpid()}) == 3          # two worker processes besides this one
        me = psutil.Process()
        procs = [os.getpid()] + [c.pid for c in me.children(recursive=True)]
        addrs = _listening(procs)
        assert addrs and {a.ip for a in addrs} == {"127.0.0.1"}
        assert 8787 not in {a.port for a in addrs}
        assert client.submit(lambda x: x * 2, 21).result() == 42
        assert all(client.run(_has_heartbeat_filter).values())
        assert scratch.is_dir()
    finally:
        cluster.close()
    assert not scratch.exists()
    gone, alive = psutil.wait_procs([psutil.Process(p) for p in set(pids.values()) if psutil.pid_exists(p)], 10)
    assert not alive


def test_closing_removes_the_folders_made_for_the_scratch_space_when_nothing_else_is_in_them(tmp_path):
    """A command's --out folder that holds only the cluster's scratch space (the command failed before writing) is
    not left behind empty; a folder something else was written to, and any folder that existed before, stay."""
    scratch = tmp_path / "out" / "sub" / ".dask"
    with start_cluster(None, 1, scratch):
        assert scratch.is_dir()
    assert not (tmp_path / "out").exists() and tmp_path.is_dir()

    scratch = tmp_path / "out2" / "sub" / ".dask"
    with start_cluster(None, 1, scratch):
        (tmp_path / "out2" / "result.json").write_text("{}")
    assert not (tmp_path / "out2" / "sub").exists()
    assert (tmp_path / "out2" / "result.json").is_file()


def test_heartbeat_failure_is_dropped_only_once_the_worker_closes():
    """distributed logs a heartbeat traceback when a heartbeat in flight meets the closing worker's connection pool
    (dask/distributed#7192); the workers' filter drops that record while the worker closes and keeps it, and every
    other record, while it runs or is paused."""
    import logging
    from types import SimpleNamespace

    from distributed.core import Status

    from drake_railcrash.cluster import HeartbeatAtCloseFilter

    def record(msg):
        return logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, msg, None, None)

    heartbeat = record("Failed to communicate with scheduler during heartbeat.")
    worker = SimpleNamespace(status=Status.running)
    f = HeartbeatAtCloseFilter(worker)
    assert f.filter(heartbeat)
    worker.status = Status.paused
    assert f.filter(heartbeat)
    for s in (Status.closing, Status.closing_gracefully, Status.closed):
        worker.status = s
        assert not f.filter(heartbeat)
        assert f.filter(record("Compute Failed"))
