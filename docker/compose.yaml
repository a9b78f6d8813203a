# fraglam job service. From the repository root:
#   docker compose -f docker/compose.yaml up --build -d     # http://127.0.0.1:8080
#   docker compose -f docker/compose.yaml logs -f
#   docker compose -f docker/compose.yaml down              # jobs and results stay in the volume
services:
  fraglam:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: fraglam:latest
    command: ["serve", "--addr", "0.0.0.0:8080", "--db", "/app/data/fraglam.db"]
    # host loopback only: the API has no authentication
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - fraglam-data:/app/data
    environment:
      RUST_LOG: info
    restart: unless-stopped
    # running jobs are cancelled and re-queued on SIGTERM; give them time to stop
    stop_grace_period: 30s

volumes:
  fraglam-data:
