"""docker/compose.yaml and docker/nginx.conf, checked without a Docker engine: the default service
is unchanged, the ``scale`` profile has PostgreSQL, Milvus standalone (etcd + MinIO + Milvus), two
API replicas and a proxy; every PCAN_* variable is a real setting with a valid value; health
checks and depends_on line up; the proxy's upstreams are exactly the replicas."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import urlsplit

import pytest
import yaml
from pydantic import BaseModel

from service.settings import Settings

REPO = Path(__file__).resolve().parents[1]
COMPOSE = REPO / "docker" / "compose.yaml"
NGINX = REPO / "docker" / "nginx.conf"
SCALE = {"postgres", "etcd", "minio", "milvus", "pcan-a", "pcan-b", "proxy"}
_VAR = re.compile(r"\$\{([A-Z0-9_]+)(?::-([^}]*))?\}")


@pytest.fixture(scope="module")
def services() -> dict[str, dict]:
    return yaml.safe_load(COMPOSE.read_text())["services"]


def substitute(value: str) -> str:
    """Compose's ${VAR:-default} with nothing set: the default."""
    return _VAR.sub(lambda m: m.group(2) or "", value)


def env_of(service: dict) -> dict[str, str]:
    env = service.get("environment") or {}
    if isinstance(env, list):
        env = dict(item.split("=", 1) for item in env)
    return {k: substitute(str(v)) for k, v in env.items()}


def setting_exists(name: str) -> bool:
    """Whether PCAN_<SECTION>__<FIELD> (or PCAN_<FIELD>) names a field of Settings."""
    parts = name.removeprefix("PCAN_").lower().split("__")
    model: type[BaseModel] = Settings
    for i, part in enumerate(parts):
        field = model.model_fields.get(part)
        if field is None:
            return False
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
        elif i != len(parts) - 1:
            return False
    return True


def test_the_default_service_is_unchanged(services) -> None:
    pcan = services["pcan"]
    assert "profiles" not in pcan  # `docker compose up` starts it, and only it
    assert pcan["build"]["dockerfile"] == "docker/Dockerfile"
    assert "8000:8000" in pcan["ports"] and "pcan-data:/data" in pcan["volumes"]
    assert not any(k.startswith(("PCAN_CATALOG", "PCAN_INDEX__BACKEND")) for k in env_of(pcan))
    assert {n for n, s in services.items() if "profiles" not in s} == {"pcan"}


def test_the_scale_profile_has_every_part(services) -> None:
    assert set(services) - {"pcan"} == SCALE
    for name in SCALE:
        assert services[name]["profiles"] == ["scale"], name
        check = services[name].get("healthcheck", {}).get("test")
        assert check and check[0] in ("CMD", "CMD-SHELL"), name
    assert services["milvus"]["command"] == ["milvus", "run", "standalone"]
    milvus_env = env_of(services["milvus"])
    assert milvus_env["ETCD_ENDPOINTS"].split(":")[0] == "etcd"
    assert milvus_env["MINIO_ADDRESS"].split(":")[0] == "minio"
    assert milvus_env["MINIO_ACCESS_KEY_ID"] == env_of(services["minio"])["MINIO_ACCESS_KEY"]


def test_depends_on_waits_for_health_of_real_services(services) -> None:
    for name, svc in services.items():
        for dep, cond in (svc.get("depends_on") or {}).items():
            assert dep in services, (name, dep)
            assert cond == {"condition": "service_healthy"}, (name, dep)
            assert "healthcheck" in services[dep], dep
    assert set(services["milvus"]["depends_on"]) == {"etcd", "minio"}
    for replica in ("pcan-a", "pcan-b"):
        assert set(services[replica]["depends_on"]) == {"postgres", "milvus"}
    assert set(services["proxy"]["depends_on"]) == {"pcan-a", "pcan-b"}


def test_every_pcan_variable_is_a_setting_with_a_valid_value(services, monkeypatch) -> None:
    for name, svc in services.items():
        env = {k: v for k, v in env_of(svc).items() if k.startswith("PCAN_")}
        unknown = [k for k in env if not setting_exists(k)]
        assert not unknown, (name, unknown)
        if not env:
            continue
        for key in list(Settings.model_fields):
            monkeypatch.delenv(f"PCAN_{key.upper()}", raising=False)
        for k, v in env.items():
            monkeypatch.setenv(k, v)
        monkeypatch.chdir(REPO / "docker")  # no .env of the checkout
        Settings()  # validates every value (JSON lists and dicts, literals, URIs)
        for k in env:
            monkeypatch.delenv(k)


def test_replicas_share_postgres_and_milvus_with_their_own_data(services, monkeypatch) -> None:
    a, b = services["pcan-a"], services["pcan-b"]
    assert env_of(a) == env_of(b) and a["build"] == b["build"] == services["pcan"]["build"]
    assert a["volumes"] != b["volumes"]  # one data dir (and its lock) per replica
    env = env_of(a)
    catalog = urlsplit(env["PCAN_CATALOG__URL"])
    pg_env = env_of(services["postgres"])
    assert catalog.scheme == "postgresql" and catalog.hostname == "postgres"
    assert (
        catalog.path == "/" + pg_env["POSTGRES_DB"] and catalog.username == pg_env["POSTGRES_USER"]
    )
    assert catalog.password == pg_env["POSTGRES_PASSWORD"]
    milvus = urlsplit(env["PCAN_INDEX__MILVUS_URI"])
    assert env["PCAN_INDEX__BACKEND"] == "milvus"
    assert (milvus.scheme, milvus.hostname, milvus.port) == ("http", "milvus", 19530)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    s = Settings()
    assert s.index.milvus_index == "IVF_FLAT" and s.index.milvus_search_params == {"nprobe": 32}


def test_the_proxy_balances_over_both_replicas(services) -> None:
    proxy = services["proxy"]
    assert "./nginx.conf:/etc/nginx/nginx.conf:ro" in proxy["volumes"]
    conf = NGINX.read_text()
    upstream = re.search(r"upstream\s+(\w+)\s*\{(.*?)\}", conf, re.S)
    assert upstream is not None
    servers = re.findall(r"^\s*server\s+([\w.-]+):(\d+)", upstream.group(2), re.M)
    replicas = {n for n, s in services.items() if env_of(s).get("PCAN_INDEX__BACKEND") == "milvus"}
    assert {host for host, _ in servers} == replicas == {"pcan-a", "pcan-b"}
    ports = {int(p) for _, p in servers}
    assert ports == {int(Settings.model_fields["api"].default.port)}  # the image's 8000
    assert f"proxy_pass http://{upstream.group(1)};" in conf
    listen = re.search(r"listen\s+(\d+);", conf)
    assert listen and f"{listen.group(1)}:{listen.group(1)}" in proxy["ports"]
    assert conf.count("{") == conf.count("}")
