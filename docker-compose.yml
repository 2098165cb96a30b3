# Production-shaped stack: PostgreSQL, Redis, the API and N workers (docker compose up --scale worker=N).
x-cvfst-env: &cvfst-env
  CVFST_DATABASE_URL: postgresql+psycopg://cvfst:cvfst@postgres:5432/cvfst
  CVFST_BROKER_URL: redis://redis:6379/0
  CVFST_API_KEYS: ${CVFST_API_KEYS:-}
  CVFST_MAX_JOB_SECONDS: ${CVFST_MAX_JOB_SECONDS:-600}

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: cvfst
      POSTGRES_PASSWORD: cvfst
      POSTGRES_DB: cvfst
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
      - "8000:8000"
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
