"""The Dask example on a LocalCluster of 2 workers equals the same shards run sequentially."""

import json
import pathlib
import sys

from conftest import copy, fronts
from test_sequence import untimed

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "examples"))
import dask_frames  # noqa: E402


def test_dask_local_cluster_equals_the_sequential_run(capture6, tmp_path):
    from dask.distributed import Client, LocalCluster

    a, b = copy(capture6, tmp_path / "a"), copy(capture6, tmp_path / "b")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        sd = dask_frames.process_distributed(client, a, a / "out", 2)
    ss = dask_frames.process_sequential(b, b / "out", 2)
    assert sd["frames"] == ss["frames"] == 6 and sd["failed"] == ss["failed"] == 0
    da, db = dask_frames.shard_dirs(a / "out", 2)[0], dask_frames.shard_dirs(b / "out", 2)[0]
    frames = fronts(da)[1:]
    assert len(frames) == 5
    for f in frames:
        for name in ["field.csv", "u.npy", "v.npy", "exx.npy", "eyy.npy", "status.npy"]:
            assert (da / "front" / f["id"] / name).read_bytes() == \
                (db / "front" / f["id"] / name).read_bytes(), (f["id"], name)
    ja, jb = (untimed(json.loads((d / "summary.json").read_text())) for d in (da, db))
    assert ja == jb
