"""``python -m fruitcount sweep GRID.toml --missions N --seed S --scheduler ADDRESS|local --out DIR``:
a sweep of settings on a Dask cluster (or a local one), its table printed and written."""

from __future__ import annotations

import argparse
import os
import sys

from . import _scale

CONNECT_TIMEOUT_S = 10


def _client(scheduler: str | None, workers: int | None):
    """The executor: None in this process, a LocalCluster for ``local``, else a Client of the
    scheduler at ``scheduler`` (refused after CONNECT_TIMEOUT_S seconds)."""
    if scheduler is None:
        return None, None
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise SystemExit(
            "error: --scheduler needs dask.distributed: pip install 'fruitcount[dask]'"
        ) from None
    if scheduler == "local":
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S), None
    except (OSError, TimeoutError) as e:
        raise SystemExit(
            f"error: no Dask scheduler answers at {scheduler} within {CONNECT_TIMEOUT_S} s ({type(e).__name__})"
        ) from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fruitcount", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("sweep", help="run a grid of settings, every point on the same missions")
    s.add_argument("grid", help="TOML file: setting = [values], e.g. pass_speed = [0.3, 0.6]")
    s.add_argument("--missions", type=int, required=True, help="missions per point")
    s.add_argument("--seed", type=int, default=0, help="the evaluation seed of every point")
    s.add_argument("--scheduler", help="a Dask scheduler's address (tcp://host:8786), or local; default: this process")
    s.add_argument("--workers", type=int, help="with --scheduler local: worker processes (default: all cores)")
    s.add_argument("--out", required=True, help="the sweep's folder (resumed when it holds the same sweep)")
    s.add_argument("--quiet", action="store_true", help="no progress line")
    args = parser.parse_args(argv)
    if args.missions < 1:
        print("error: the number of missions must be at least 1", file=sys.stderr)
        return 2
    client, cluster = _client(args.scheduler, args.workers)
    try:
        r = _scale.sweep(
            args.grid,
            missions=args.missions,
            seed=args.seed,
            out_dir=args.out,
            executor=client,
            progress=False if args.quiet else None,
        )
    except (ValueError, TypeError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    print(r["table"], end="")
    print(f"wrote {args.out}/summary.txt, summary.csv and the figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
