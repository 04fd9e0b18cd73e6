"""`pcan reindex`: recompute every stored descriptor with the configured model."""

from __future__ import annotations

from pathlib import Path

import typer


def reindex(
    data_dir: Path | None = typer.Option(None, help="Map data dir (default from settings)."),
    model: Path | None = typer.Option(None, help="ONNX model (default from settings)."),
    batch_size: int = typer.Option(16, min=1, help="Clouds per model call."),
    online: bool = typer.Option(
        False,
        "--online",
        help="Ask the running service at --url to roll --model out without downtime "
        "(POST /v1/admin/reindex; the path is read on the server) and follow its progress.",
    ),
    url: str = typer.Option("http://127.0.0.1:8000", help="--online: the service."),
    key: str | None = typer.Option(
        None, envvar="PCAN_ADMIN_KEY", help="--online: an admin key (or $PCAN_ADMIN_KEY)."
    ),
    sha256: str | None = typer.Option(None, help="--online: the sha256 the model must have."),
    wait: bool = typer.Option(True, help="--online: follow the rollout until it ends."),
) -> None:
    """Re-embed the stored prepared clouds with a new model: offline (the service stopped,
    the data dir locked) or, with --online, by the running service while it serves."""
    from tqdm import tqdm

    if online:
        if model is None:
            typer.echo("pcan reindex --online needs --model (a path on the server)", err=True)
            raise typer.Exit(2)
        raise typer.Exit(_online(url, key, str(model.absolute()), sha256, wait))

    from service.factory import get_engine, get_index
    from service.index.lock import DataDirBusy, DataDirLock
    from service.settings import Settings

    settings = Settings()
    if data_dir is not None:
        settings.index.data_dir = data_dir
    if model is not None:
        settings.model.path = model
    engine = get_engine(settings)
    try:
        lock = DataDirLock(settings.index.data_dir, "pcan reindex").acquire()
    except DataDirBusy as exc:
        typer.echo(f"pcan reindex: {exc.detail}", err=True)
        raise typer.Exit(2) from None
    # not opened: reindex replaces the descriptors another model left
    index = get_index(settings, model_sha=engine.sha, dim=engine.descriptor_dim, open=False)
    bar = tqdm(desc="reindex", unit="submap")

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    from service.errors import CorruptCloud

    try:
        done = index.reindex(
            lambda clouds: engine.embed(clouds).descriptors,
            engine.sha,
            batch_size=batch_size,
            progress=progress,
        )
    except CorruptCloud as exc:  # a damaged stored cloud: the batches before it are kept
        bar.close()
        index.close()
        lock.release()
        typer.echo(f"pcan reindex: {exc.detail}", err=True)
        raise typer.Exit(1) from None
    bar.close()
    typer.echo(f"reindexed {done} submaps with model {engine.sha[:12]}")
    if index.reindex_skipped:
        typer.echo(
            f"{len(index.reindex_skipped)} submaps have no stored cloud and were left "
            f"(e.g. {index.reindex_skipped[0]}): re-ingest or delete them",
            err=True,
        )
        lock.release()
        raise typer.Exit(1)
    index.close()
    lock.release()


def register(app: typer.Typer) -> None:
    """Add these commands to ``pcan``."""
    app.command("reindex")(reindex)


POLL_S = 0.5  # between status reads while following a rollout
IDLE_GRACE_S = 3.0  # "idle" this long after a start: the rollout was lost


def _online(url: str, key: str | None, model: str, sha256: str | None, wait: bool) -> int:
    """Start a rollout on the service and follow it; the exit code (0 done, 1 failed)."""
    import time

    from tqdm import tqdm

    from service.client import PcanClient, PcanClientError

    with PcanClient(url, key=key) as client:
        try:
            st = client.start_reindex(model, sha256=sha256)
        except PcanClientError as exc:
            typer.echo(f"pcan reindex --online: {exc}", err=True)
            return 2
        typer.echo(f"rollout {st['from_sha'][:12]} -> {st['to_sha'][:12]} started on {url}")
        if not wait:
            return 0
        bar = tqdm(desc="re-embed", unit="submap")
        idle_since = None
        try:
            while st["state"] not in ("done", "failed"):
                time.sleep(POLL_S)
                st = client.reindex_status()
                bar.total, bar.n = st["total"], st["done"]
                bar.set_postfix(state=st["state"], replayed=st["replayed"])
                # "idle" after a start: the service restarted and the rollout is gone (a short
                # grace, should the status be read before the rollout's thread reports)
                if st["state"] != "idle":
                    idle_since = None
                elif idle_since is None:
                    idle_since = time.monotonic()
                elif time.monotonic() - idle_since > IDLE_GRACE_S:
                    bar.close()
                    typer.echo(
                        "pcan reindex --online: the service reports no rollout (idle): it was "
                        "lost, most likely in a restart, and the old model serves. Start it "
                        "again.",
                        err=True,
                    )
                    return 1
        except PcanClientError as exc:
            bar.close()
            typer.echo(f"pcan reindex --online: lost the service while following: {exc}", err=True)
            return 1
        bar.close()
    if st["state"] == "failed":
        typer.echo(f"rollout failed ({st['error']}); the old model keeps serving", err=True)
        return 1
    typer.echo(
        f"rollout done: model {st['to_sha'][:12]} serves ({st['done']} submaps re-embedded, "
        f"{st['replayed']} changes replayed)"
    )
    return 0
