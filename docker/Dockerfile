# Runtime image: ONNX Runtime + faiss + the app + the demo model. No torch.
# Build from the repository root:  docker build -f docker/Dockerfile -t pcan-service .
FROM python:3.11-slim AS base
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1

# Dependency layer: only the runtime dependencies (changes rarely).
WORKDIR /app
COPY pyproject.toml README.md ./
RUN python -c "import tomllib; d=tomllib.load(open('pyproject.toml','rb')); print('\n'.join(d['project']['dependencies']))" > /tmp/req.txt \
    && pip install -r /tmp/req.txt

# App layer: the serving half only (no model_export, no bench; `pcan --help` says the training
# commands are not available here). The grouping kernels are compiled once here (numba caches the
# machine code beside the installed module), so a container does not compile them at every start.
COPY service ./service
RUN pip install --no-deps . \
    && cd / && python -c "import numpy as np; from service.pointcloud.grouping import group; group(np.random.default_rng(0).uniform(-1, 1, (4096, 3)).astype(np.float32))" \
    && useradd --create-home --uid 10001 pcan \
    && mkdir -p /data && chown pcan /data

USER pcan
ENV PCAN_INDEX__DATA_DIR=/data PCAN_API__HOST=0.0.0.0 PCAN_API__PORT=8000 \
    PCAN_MODEL__PATH=/app/service/model/demo/model.onnx
EXPOSE 8000
VOLUME ["/data"]
# start-period: engine=auto measures every engine at a first start (20-50 s on 2 cores), then reads its choice from /data/compiled
HEALTHCHECK --interval=15s --timeout=3s --start-period=120s --retries=3 \
    CMD python -c "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=2).status == 200 else 1)"
CMD ["pcan", "serve"]
