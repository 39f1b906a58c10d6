# ScanCloud at scale: the same processes as `scancloud up`, apart, meeting through a Zenoh router.
#   cp .env.example .env       # then set the three tokens in .env (16+ characters each)
#   docker compose up --build
# gives the router (tcp 7447), the service (REST, viewer at http://localhost:8000/viewer), the
# policy server (:8100), the RoI worker, a lawnmower cart (`simulator`) and the adaptive cart
# (`adaptive-cart`, every move asked of the policy server). Every command is a `scancloud`
# subcommand (the image's entry point); tests/unit/test_compose.py checks each one parses.
# With TLS and the router's access control:
#   deploy/make-certs.sh && docker compose -f docker-compose.yml -f docker-compose.secure.yml up
# (docs/security.md). Every process is a Zenoh client of the router: peers would expect to
# reach each other directly.
x-scancloud: &scancloud
  build: .
  image: scancloud:latest
  restart: on-failure
  environment: &env
    SCANCLOUD_LOG_LEVEL: INFO
    SCANCLOUD_ZENOH_MODE: client
    # what the workers and carts send: they store surveys, frames, analyses and rewards
    SCANCLOUD_TOKEN: ${SCANCLOUD_WRITE_TOKEN:?set SCANCLOUD_WRITE_TOKEN in .env}

services:
  zenoh:
    image: eclipse/zenoh:1.10.2  # the router, same release line as the eclipse-zenoh package
    command: ["-c", "/etc/zenoh/router.json5"]
    volumes:
      - ./deploy/zenoh-router.json5:/etc/zenoh/router.json5:ro
    ports:
      - "7447:7447"
    restart: unless-stopped

  service:
    <<: *scancloud
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data",
              "--zenoh-listen", "", "--zenoh-connect", "tcp/zenoh:7447"]
    environment:
      <<: *env
      SCANCLOUD_DUCKDB_MEMORY_LIMIT: 4GB
      # outside dev mode the service refuses to start with missing, default or short tokens
      SCANCLOUD_WRITE_TOKEN: ${SCANCLOUD_WRITE_TOKEN:?set SCANCLOUD_WRITE_TOKEN in .env}
      SCANCLOUD_SQL_TOKEN: ${SCANCLOUD_SQL_TOKEN:?set SCANCLOUD_SQL_TOKEN in .env}
      SCANCLOUD_ADMIN_TOKEN: ${SCANCLOUD_ADMIN_TOKEN:?set SCANCLOUD_ADMIN_TOKEN in .env}
      SCANCLOUD_READ_TOKEN: ${SCANCLOUD_READ_TOKEN:-}  # empty: the GET routes are open
    volumes:
      - scancloud-data:/data
    ports:
      - "8000:8000"
    depends_on:
      - zenoh
    healthcheck:
      test: ["CMD", "python", "-c", "import httpx; httpx.get('http://127.0.0.1:8000/readyz').raise_for_status()"]
      interval: 5s
      retries: 20

  policy:
    <<: *scancloud
    # the shipped actor; to serve another, mount it and add "--checkpoint", "/models/actor.pt"
    # (a changed file is reloaded without dropping requests, SCANCLOUD_POLICY_RELOAD_POLL_S)
    command: ["policy", "--host", "0.0.0.0", "--port", "8100"]
    environment:
      <<: *env
      SCANCLOUD_POLICY_ADMIN_TOKEN: ${SCANCLOUD_ADMIN_TOKEN:?set SCANCLOUD_ADMIN_TOKEN in .env}
    ports:
      - "8100:8100"
    healthcheck:
      test: ["CMD", "python", "-c", "import httpx; httpx.get('http://127.0.0.1:8100/readyz').raise_for_status()"]
      interval: 5s
      retries: 20

  roi-worker:
    <<: *scancloud
    command: ["roi-worker", "--url", "http://service:8000", "--every-points", "500"]
    depends_on:
      service:
        condition: service_healthy

  simulator:
    <<: *scancloud
    restart: "no"
    command: ["simulate", "--survey", "compose-lawnmower", "--url", "http://service:8000",
              "--zenoh-connect", "tcp/zenoh:7447"]
    depends_on:
      service:
        condition: service_healthy

  adaptive-cart:
    <<: *scancloud
    restart: "no"
    command: ["cart", "--survey", "compose-adaptive", "--url", "http://service:8000",
              "--policy-url", "http://policy:8100", "--zenoh-connect", "tcp/zenoh:7447"]
    depends_on:
      service:
        condition: service_healthy
      policy:
        condition: service_healthy

volumes:
  scancloud-data:
