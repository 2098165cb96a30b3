# Production-shaped stack: PostgreSQL, Redis, the API and N workers (docker compose up --scale worker=N).
# Secrets come from the environment (or an .env file beside this one): CVFST_DB_PASSWORD is required.
# The API is published on 127.0.0.1 only; to publish it on every interface set CVFST_BIND=0.0.0.0 *and*
# CVFST_API_KEYS (comma-separated keys), so that it is not open to anyone who can reach the host.
x-cvfst-env: &cvfst-env
  CVFST_DATABASE_URL: postgresql+psycopg://cvfst:${CVFST_DB_PASSWORD:?set CVFST_DB_PASSWORD}@postgres:5432/cvfst
  CVFST_BROKER_URL: redis://redis:6379/0
  CVFST_API_KEYS: ${CVFST_API_KEYS:-}
  CVFST_MAX_JOB_SECONDS: ${CVFST_MAX_JOB_SECONDS:-600}

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: cvfst
      POSTGRES_PASSWORD: ${CVFST_DB_PASSWORD:?set CVFST_DB_PASSWORD}
      POSTGRES_DB: cvfst
    # Each API process pools up to CVFST_API_THREADS + 5 connections (40 + 5 by default; two processes),
    # each worker a few: room for those and some workers.
    command: ["postgres", "-c", "max_connections=300"]
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U cvfst -d cvfst"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7
    # Append-only file: queued messages survive a Redis restart (the reaper covers the rest).
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  api:
    build: .
    image: cvfst:latest
    environment:
      <<: *cvfst-env
    ports:
      - "${CVFST_BIND:-127.0.0.1}:${CVFST_PORT:-8000}:8000"
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/openapi.json', timeout=4)"]
      interval: 15s
      timeout: 5s
      retries: 3
      start_period: 20s
    restart: unless-stopped

  worker:
    build: .
    image: cvfst:latest
    # One job at a time per container; scale out with --scale worker=N.
    command: ["celery", "-A", "worker.celery_app", "worker", "--concurrency", "1", "--pool", "prefork",
              "--loglevel", "INFO", "--without-gossip", "--without-mingle", "--without-heartbeat"]
    environment:
      <<: *cvfst-env
      CVFST_MIGRATE_ON_START: "false"
    depends_on:
      api:
        condition: service_healthy
      redis:
        condition: service_healthy
    healthcheck:
      # The worker's reaper thread writes a heartbeat row every few seconds.
      test: ["CMD", "python", "-m", "worker.health"]
      interval: 30s
      timeout: 10s
      retries: 3
      start_period: 30s
    stop_grace_period: 60s
    restart: unless-stopped

volumes:
  pgdata:
  redisdata:
