# A clinic deployment on one host: the official Zenoh router, the server and the simulated KUKA adapter.
#   docker compose -f docker/compose.yaml up --build
#   docker compose -f docker/compose.yaml run --rm server cuffguard users create admin@clinic.example --role admin
# Every CuffGuard process is a Zenoh client of the router (no multicast scouting). The server's port is
# published on loopback only: put a reverse proxy with https in front of it (docs/deployment.md).
# tests/docker/test_compose.py checks that commands, ports and environment names match the CLI/settings.
services:
  zenohd:
    image: eclipse/zenoh:1.10.2
    command: ["--listen", "tcp/0.0.0.0:7447", "--no-multicast-scouting"]
    restart: unless-stopped
    # Machines other than this host (a robot PC, a camera laptop) reach the router here; see
    # docker/zenoh/router-mtls-acl.json5 for TLS + access control before exposing it beyond a LAN.
    ports: ["7447:7447"]

  server:
    build: { context: .., dockerfile: docker/Dockerfile, target: server }
    image: cuffguard-server
    depends_on: [zenohd]
    restart: unless-stopped
    environment:
      CUFFGUARD_HOST: "0.0.0.0"
      CUFFGUARD_PORT: "8000"
      CUFFGUARD_DB: /data/cuffguard.db
      CUFFGUARD_ZENOH_MODE: client
      CUFFGUARD_ZENOH_CONNECT: tcp/zenohd:7447
      CUFFGUARD_COOKIE_SECURE: "auto"
      CUFFGUARD_DEMO: "0"
    # Wait for the router instead of failing when it is not up yet (connect timeout -1 = retry forever).
    command: ["cuffguard", "server", "--cfg", "connect/timeout_ms:-1"]
    ports: ["127.0.0.1:8000:8000"]
    volumes: ["cuffguard-data:/data"]

  kuka-sim:
    build: { context: .., dockerfile: docker/Dockerfile, target: adapter }
    image: cuffguard-adapter
    depends_on: [zenohd]
    restart: unless-stopped
    command: ["kuka-sim", "--id", "sim-1", "--patient", "input", "--mode", "client",
              "--connect", "tcp/zenohd:7447", "--cfg", "connect/timeout_ms:-1"]

volumes:
  cuffguard-data: {}
