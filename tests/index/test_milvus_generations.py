"""The Milvus generations' session advisory locks (``Leases``, service/index/milvus_generations.py)
on a real PostgreSQL: a lost session takes its locks again on the next call, and a drop
(``exclusive``) does not keep ``share`` waiting while it reads the catalog."""

from __future__ import annotations

import threading

import psycopg
import pytest

from service.errors import StorageUnavailable
from service.index.milvus_generations import Leases


def test_a_lost_session_takes_every_held_lock_again(pg_url: str) -> None:
    """Regression: a reconnect forgot the locks held (``_held`` cleared, none taken again), so
    another replica could drop the generation this one still serves."""
    mine, other = Leases(pg_url, "scope"), Leases(pg_url, "scope")
    try:
        mine.share("pcan_g1")
        with other.exclusive("pcan_g1") as free:
            assert not free
        with psycopg.connect(pg_url, autocommit=True) as admin:  # e.g. PostgreSQL restarted
            admin.execute(
                "SELECT pg_terminate_backend(pid) FROM pg_stat_activity"
                " WHERE datname = current_database() AND application_name = 'pcan-lease'"
            )
        mine.share("pcan_g2")  # the next call: a new session, pcan_g1 taken again first
        for prefix in ("pcan_g1", "pcan_g2"):
            with other.exclusive(prefix) as free:
                assert not free, prefix
        mine.unshare("pcan_g1")
        with other.exclusive("pcan_g1") as free:
            assert free
    finally:
        mine.close()
        other.close()


def test_a_share_does_not_wait_for_a_drop_in_progress(pg_url: str) -> None:
    """Regression (a deadlock): ``exclusive`` held the leases' mutex across its body, which reads
    the catalog (the index lock), while a switch holding the index lock waited in ``share``."""
    leases = Leases(pg_url, "scope")
    try:
        with leases.exclusive("pcan") as free:
            assert free
            sharing = threading.Thread(target=leases.share, args=("pcan_g1",), daemon=True)
            sharing.start()
            sharing.join(10)
            assert not sharing.is_alive(), "share waited for the drop's body"
            with pytest.raises(StorageUnavailable, match="being dropped"):
                leases.share("pcan")  # the one being dropped is named nowhere any more
        other = Leases(pg_url, "scope")
        try:
            with other.exclusive("pcan_g1") as free:
                assert not free  # held by the share that went on
            with other.exclusive("pcan") as free:
                assert free  # the drop's lock released
        finally:
            other.close()
    finally:
        leases.close()
