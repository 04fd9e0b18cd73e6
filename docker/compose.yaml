# docker compose -f docker/compose.yaml up --build
#   one process, SQLite + faiss in a named volume (the default; as `make serve`).
# docker compose -f docker/compose.yaml --profile scale up --build
#   the scale-out stack: PostgreSQL (catalog) + Milvus standalone (etcd + MinIO + Milvus: vectors)
#   + two stateless API replicas behind nginx on port 8080 (docker/nginx.conf).
# Set PCAN_AUTH__WRITE_KEYS (JSON list) to enable map writes, e.g. in a .env file beside this one.
services:
  pcan:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8000:8000"
    environment:
      PCAN_MODEL__THREADS: "1"  # per request; one worker per core (bench/RESULTS.md)
      PCAN_API__WORKER_THREADS: "2"
      PCAN_AUTH__WRITE_KEYS: ${PCAN_AUTH__WRITE_KEYS:-[]}
      PCAN_AUTH__READ_KEYS: ${PCAN_AUTH__READ_KEYS:-[]}
    volumes:
      - pcan-data:/data
    restart: unless-stopped

  # --- profile "scale" -------------------------------------------------------------------------
  postgres:
    profiles: ["scale"]
    image: postgres:15
    environment:
      POSTGRES_USER: pcan
      POSTGRES_PASSWORD: ${SCALE_POSTGRES_PASSWORD:-pcan}
      POSTGRES_DB: pcan
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U pcan -d pcan"]
      interval: 10s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  etcd:
    profiles: ["scale"]
    image: quay.io/coreos/etcd:v3.5.18
    environment:
      ETCD_AUTO_COMPACTION_MODE: revision
      ETCD_AUTO_COMPACTION_RETENTION: "1000"
      ETCD_QUOTA_BACKEND_BYTES: "4294967296"
      ETCD_SNAPSHOT_COUNT: "50000"
    command: >-
      etcd -advertise-client-urls=http://etcd:2379 -listen-client-urls http://0.0.0.0:2379
      --data-dir /etcd
    volumes:
      - etcd-data:/etcd
    healthcheck:
      test: ["CMD", "etcdctl", "endpoint", "health"]
      interval: 30s
      timeout: 20s
      retries: 3
    restart: unless-stopped

  minio:
    profiles: ["scale"]
    image: minio/minio:RELEASE.2024-12-18T13-15-44Z
    environment:
      MINIO_ACCESS_KEY: ${SCALE_MINIO_ACCESS_KEY:-minioadmin}
      MINIO_SECRET_KEY: ${SCALE_MINIO_SECRET_KEY:-minioadmin}
    command: minio server /minio_data --console-address ":9001"
    volumes:
      - minio-data:/minio_data
    healthcheck:
      test: ["CMD", "curl", "-f", "http://localhost:9000/minio/health/live"]
      interval: 30s
      timeout: 20s
      retries: 3
    restart: unless-stopped

  milvus:
    profiles: ["scale"]
    # the version the server tests run (tests/milvus_server.py: the `milvus` 2.3.5 package, the
    # same standalone binary). A data volume written by a newer Milvus cannot be opened by it.
    image: milvusdb/milvus:v2.3.5
    command: ["milvus", "run", "standalone"]
    security_opt:
      - seccomp:unconfined
    environment:
      ETCD_ENDPOINTS: etcd:2379
      MINIO_ADDRESS: minio:9000
      MINIO_ACCESS_KEY_ID: ${SCALE_MINIO_ACCESS_KEY:-minioadmin}
      MINIO_SECRET_ACCESS_KEY: ${SCALE_MINIO_SECRET_KEY:-minioadmin}
    volumes:
      - milvus-data:/var/lib/milvus
    depends_on:
      etcd:
        condition: service_healthy
      minio:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-f", "http://localhost:9091/healthz"]
      interval: 30s
      start_period: 90s
      timeout: 20s
      retries: 3
    restart: unless-stopped

  # Two stateless replicas: the catalog in PostgreSQL, the vectors in the shared Milvus; the data
  # dir holds only the replica's lock. A write acknowledged by one is searchable on both.
  pcan-a: &replica
    profiles: ["scale"]
    build:
      context: ..
      dockerfile: docker/Dockerfile
    environment: &replica-env
      PCAN_MODEL__THREADS: "1"
      PCAN_API__WORKER_THREADS: "2"
      PCAN_CATALOG__URL: postgresql://pcan:${SCALE_POSTGRES_PASSWORD:-pcan}@postgres:5432/pcan
      PCAN_INDEX__BACKEND: milvus
      PCAN_INDEX__MILVUS_URI: http://milvus:19530
      PCAN_INDEX__MILVUS_INDEX: IVF_FLAT
      PCAN_INDEX__MILVUS_INDEX_PARAMS: '{"nlist": 1024}'
      PCAN_INDEX__MILVUS_SEARCH_PARAMS: '{"nprobe": 32}'
      PCAN_AUTH__WRITE_KEYS: ${PCAN_AUTH__WRITE_KEYS:-[]}
      PCAN_AUTH__READ_KEYS: ${PCAN_AUTH__READ_KEYS:-[]}
    volumes:
      - pcan-a-data:/data
    depends_on:
      postgres:
        condition: service_healthy
      milvus:
        condition: service_healthy
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=2).status == 200 else 1)"
      interval: 15s
      timeout: 3s
      start_period: 120s
      retries: 3
    restart: unless-stopped

  pcan-b:
    <<: *replica
    environment: *replica-env
    volumes:
      - pcan-b-data:/data

  proxy:
    profiles: ["scale"]
    image: nginx:1.27-alpine
    ports:
      - "8080:8080"
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
    depends_on:
      pcan-a:
        condition: service_healthy
      pcan-b:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8080/healthz"]
      interval: 15s
      timeout: 3s
      retries: 3
    restart: unless-stopped

volumes:
  pcan-data:
  postgres-data:
  etcd-data:
  minio-data:
  milvus-data:
  pcan-a-data:
  pcan-b-data:
