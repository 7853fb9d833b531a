"""Spread a capture's frames over a dask.distributed cluster and gather one result.

Each worker runs one shard of `dicurve.process` (``shard=(k, n)``: the frames whose position in
the capture order is k-1 modulo n) into a folder of its own; `dicurve.merge` then joins the
shards' frame folders and writes ``summary.json``, ``curvature.csv`` and ``report.html``. The
result is exactly what the same shards give run one after the other on one machine
(:func:`process_sequential`; ``python/tests/test_dask.py`` checks it bit for bit). Within a
shard each front frame starts from the previous front frame *of that shard*, so front-frame
values can differ from an unsharded ``process`` within the solver's tolerance (docs/capture.md).

The workers need the capture folder and the output folder at the same paths (a shared file
system; on one machine, a ``LocalCluster``). Usage::

    python dask_frames.py CAPTURE OUT [--workers N] [--scheduler tcp://HOST:8786]

With no ``--scheduler`` a ``LocalCluster`` of N worker processes (one thread each, the
correlation's own threads inside) is started.
"""

import argparse
import pathlib

import dicurve


def shard_dirs(out, n):
    """The output folder of each shard, shard 1 first (the merged result goes there)."""
    return [pathlib.Path(out) / f"shard-{k}-of-{n}" for k in range(1, n + 1)]


def process_distributed(client, capture, out, n):
    """`process` in n shards on the cluster of `client`, merged: the merged summary."""
    dirs = shard_dirs(out, n)
    futures = [
        client.submit(dicurve.process, str(capture), str(d), shard=(k, n), pure=False)
        for k, d in enumerate(dirs, start=1)
    ]
    client.gather(futures)  # re-raises a shard's exception here
    return dicurve.merge(dirs[0], dirs[1:])


def process_sequential(capture, out, n):
    """The same n shards one after the other in this process, merged: the reference result."""
    dirs = shard_dirs(out, n)
    for k, d in enumerate(dirs, start=1):
        dicurve.process(capture, d, shard=(k, n))
    return dicurve.merge(dirs[0], dirs[1:])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("capture", type=pathlib.Path)
    p.add_argument("out", type=pathlib.Path)
    p.add_argument("--workers", type=int, default=2, help="shards (and local workers)")
    p.add_argument("--scheduler", help="address of a running scheduler (default: a LocalCluster)")
    a = p.parse_args()
    from dask.distributed import Client, LocalCluster

    if a.scheduler:
        client = Client(a.scheduler)
    else:
        client = Client(LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True))
    with client:
        s = process_distributed(client, a.capture, a.out, a.workers)
    print(f"{s['frames']} frames ({s['failed']} failed) in {s['total_s']:.2f} s; {s['summary']}")


if __name__ == "__main__":
    main()
