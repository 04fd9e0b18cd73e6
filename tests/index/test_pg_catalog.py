"""PostgreSQL catalog specifics: migrations at open, a gap-safe change log under concurrent
writers in separate pools (as separate replicas), and connection loss -> StorageUnavailable ->
recovery. The behaviour shared with SQLite is in test_backend_contract.py."""

from __future__ import annotations

import json
import logging
import threading

import numpy as np
import psycopg
import pytest

from pghelpers import outage
from service.errors import ModelMismatch, StorageUnavailable
from service.index.catalog.postgres import SCHEMA_VERSION, PgCatalog
from service.redaction import redact_url
from service.settings import Settings

D = 16
SHA = "d" * 64


def desc(seed: int) -> np.ndarray:
    x = np.random.default_rng(seed).normal(size=D).astype(np.float32)
    return x / np.linalg.norm(x)


def test_migrations_run_once_and_concurrently(pg_url: str) -> None:
    cats: list[PgCatalog] = []
    errors: list[BaseException] = []

    def open_one() -> None:
        try:
            cats.append(PgCatalog(pg_url, descriptor_dim=D, pool_size=1))
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=open_one) for _ in range(4)]  # four replicas start at once
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    try:
        assert {c.uuid for c in cats} == {cats[0].uuid}
        assert cats[0].get_meta("schema_version") == str(SCHEMA_VERSION)
        cats[0].put(id="a", descriptor=desc(0), model_sha=SHA)
        assert [m["name"] for m in cats[1].maps()] == ["default"] and cats[2].count() == 1
    finally:
        for c in cats:
            c.close()
    with pytest.raises(ModelMismatch):
        PgCatalog(pg_url, descriptor_dim=D * 2)
    with psycopg.connect(pg_url, autocommit=True) as conn:
        conn.execute("UPDATE meta SET value = %s WHERE key = 'schema_version'", (str(99),))
    with pytest.raises(RuntimeError, match="schema version 99"):
        PgCatalog(pg_url, descriptor_dim=D)


def test_change_log_has_no_gaps_for_a_tailing_reader(pg_url: str) -> None:
    """Writers in four pools commit while a reader tails by seq: it must see every change."""
    writers = [PgCatalog(pg_url, descriptor_dim=D, pool_size=1) for _ in range(4)]
    reader = PgCatalog(pg_url, descriptor_dim=D, pool_size=1)
    done = threading.Event()
    seen: list[int] = []
    errors: list[BaseException] = []

    def write(w: int) -> None:
        try:
            for i in range(40):
                writers[w].put(id=f"w{w}-{i % 7}", descriptor=desc(i), model_sha=SHA, upsert=True)
        except BaseException as exc:
            errors.append(exc)

    def tail() -> None:
        gen = 0
        while True:
            last = done.is_set()
            changes = reader.changes_since(gen)
            seen.extend(s for s, _, _ in changes)
            if changes:
                gen = changes[-1][0]
            if last:
                return

    threads = [threading.Thread(target=write, args=(w,)) for w in range(4)]
    tailer = threading.Thread(target=tail)
    tailer.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    done.set()
    tailer.join()
    try:
        assert not errors, errors
        everything = [s for s, _, _ in reader.changes_since(0)]
        assert seen == everything and len(everything) == 4 * 40 + 4 * (40 - 7)
        assert reader.count() == 4 * 7
    finally:
        for c in [*writers, reader]:
            c.close()


def test_connection_loss_is_storage_unavailable_then_recovers(pg_url: str) -> None:
    cat = PgCatalog(pg_url, descriptor_dim=D, pool_size=2, timeout_s=1.0)
    try:
        cat.put(id="kept", descriptor=desc(1), model_sha=SHA)
        gen = cat.generation()
        with outage(pg_url):
            with pytest.raises(StorageUnavailable, match="cannot be read"):
                cat.count()
            with pytest.raises(StorageUnavailable, match="cannot be written"):
                cat.put(id="lost", descriptor=desc(2), model_sha=SHA)
            assert cat.write_error is not None and not cat.probe_write()
        assert cat.probe_write() and cat.write_error is None
        assert cat.count() == 1 and cat.generation() == gen
        cat.put(id="after", descriptor=desc(3), model_sha=SHA)
        assert cat.existing(["kept", "lost", "after"]) == {"kept", "after"}
    finally:
        cat.close()


def test_unreachable_server_at_open_is_storage_unavailable() -> None:
    with pytest.raises(StorageUnavailable, match="cannot be reached"):
        PgCatalog("postgresql://postgres@127.0.0.1:1/none", descriptor_dim=D, timeout_s=1.0)


def test_the_password_never_reaches_info(monkeypatch: pytest.MonkeyPatch) -> None:
    url = "postgresql://pcan:s3cret@db.example:5432/maps"
    assert redact_url(url) == "postgresql://pcan:***@db.example:5432/maps"
    monkeypatch.setenv("PCAN_CATALOG__URL", url)
    public = Settings().public_dict()
    assert public["catalog"]["url"] == redact_url(url) and "s3cret" not in str(public)


@pytest.mark.parametrize(
    ("url", "shown"),
    [
        # regression: a password in the query string reached /v1/info and the logs
        ("postgresql://u@h/db?password=s3cret", "postgresql://u@h/db?password=***"),
        ("postgresql://u@h/db?sslmode=require&sslpassword=s3cret",
         "postgresql://u@h/db?sslmode=require&sslpassword=***"),
        ("postgresql://u:pw1@h:5432/db?PASSWORD=s3cret", "postgresql://u:***@h:5432/db?PASSWORD=***"),
        ("postgresql://u@h/db?password=s%33cret", "postgresql://u@h/db?password=***"),
        ("host=h user=u password=s3cret dbname=d", "host=h user=u password=*** dbname=d"),
        ("host=h password='s3 cret\\'x' dbname=d", "host=h password=*** dbname=d"),
        ("http://root:s3cret@127.0.0.1:19530?token=s3cret", "http://root:***@127.0.0.1:19530?token=***"),
        ("postgresql://u@h/db?application_name=pcan", "postgresql://u@h/db?application_name=pcan"),
    ],
)  # fmt: skip
def test_every_secret_libpq_accepts_is_masked(url: str, shown: str, monkeypatch) -> None:
    assert redact_url(url) == shown
    assert "s3cret" not in redact_url(url) and "s3 cret" not in redact_url(url)
    if url.startswith("postgresql://"):  # the setting takes URLs only
        monkeypatch.setenv("PCAN_CATALOG__URL", url)
        assert "s3cret" not in json.dumps(Settings().public_dict())


def test_a_query_string_password_never_reaches_the_logs(
    pg_url: str, caplog: pytest.LogCaptureFixture
) -> None:
    """Trust auth ignores the password, so the catalog opens; nothing it logs or names has it."""
    url = pg_url + ("&" if "?" in pg_url else "?") + "password=s3cret"
    with caplog.at_level(logging.DEBUG):
        cat = PgCatalog(url, descriptor_dim=D)
        try:
            assert "s3cret" not in cat.path
        finally:
            cat.close()
    assert caplog.records and all("s3cret" not in r.getMessage() for r in caplog.records)
