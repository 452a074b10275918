# docker compose -f docker/compose.yaml up --build
#   one instance, its jobs and results on a volume (SQLite): port 8080
# docker compose -f docker/compose.yaml --profile fleet up --build proxy
#   PostgreSQL, three service replicas sharing its queue, and nginx in
#   front of them on one port (8081); see docs/deploy.md
# (tests/integration/cli_test.py checks this file against the binaries'
# --help and the Dockerfile; there is no Docker engine in the tests)
services:
  cranedyn:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["--data", "/var/lib/cranedyn"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - cranedyn-data:/var/lib/cranedyn
    read_only: true
    tmpfs:
      - /tmp
    restart: unless-stopped
    stop_grace_period: 90s # SIGTERM: the jobs it runs finish (each within --max-wall, 60 s)
    deploy:
      resources:
        limits:
          cpus: "2"
          memory: 2g

  postgres:
    profiles: ["fleet"]
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: cranedyn
      POSTGRES_PASSWORD: cranedyn # change it: docs/deploy.md
      POSTGRES_DB: cranedyn
    volumes:
      - cranedyn-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "cranedyn"]
      interval: 5s
      retries: 20
    restart: unless-stopped

  fleet:
    profiles: ["fleet"]
    build:
      context: ..
      dockerfile: docker/Dockerfile
    environment:
      CRANEDYN_DATABASE: postgresql://cranedyn:cranedyn@postgres:5432/cranedyn
    depends_on:
      postgres:
        condition: service_healthy
    read_only: true
    tmpfs:
      - /tmp
    restart: unless-stopped
    stop_grace_period: 90s
    deploy:
      replicas: 3
      resources:
        limits:
          cpus: "2"
          memory: 2g

  proxy:
    profiles: ["fleet"]
    image: nginx:1.25-alpine
    volumes:
      - ./nginx-fleet.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "127.0.0.1:8081:8081"
    depends_on:
      - fleet
    restart: unless-stopped

volumes:
  cranedyn-data:
  cranedyn-pg:
