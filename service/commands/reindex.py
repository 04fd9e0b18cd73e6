"""`pcan reindex`: recompute every stored descriptor with the configured model."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("reindex")
    def reindex(
        data_dir: Path | None = typer.Option(None, help="Map data dir (default from settings)."),
        model: Path | None = typer.Option(None, help="ONNX model (default from settings)."),
        batch_size: int = typer.Option(16, min=1, help="Clouds per model call."),
    ) -> None:
        """Re-embed the stored prepared clouds with a new model (run with the service stopped)."""
        from tqdm import tqdm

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

        done = index.reindex(
            lambda clouds: engine.embed(clouds).descriptors,
            engine.sha,
            batch_size=batch_size,
            progress=progress,
        )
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
