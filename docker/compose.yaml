# docker compose -f docker/compose.yaml up --build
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
volumes:
  pcan-data:
