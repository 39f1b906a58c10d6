# ScanCloud at scale: processes apart, meeting through a Zenoh router.
# docker compose up  -> router, service (REST on :8000), one simulated cart, the RoI worker.
services:
  zenoh:
    image: eclipse/zenoh:1.10.2  # the router, same release line as the eclipse-zenoh package
    command: ["-l", "tcp/0.0.0.0:7447", "--no-multicast-scouting"]
    ports:
      - "7447:7447"

  service:
    build: .
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data",
              "--zenoh-listen", "", "--zenoh-connect", "tcp/zenoh:7447"]
    environment:
      SCANCLOUD_ZENOH_MODE: peer
      SCANCLOUD_LOG_LEVEL: INFO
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

  simulator:
    build: .
    command: ["simulate", "--survey", "compose-demo", "--url", "http://service:8000",
              "--zenoh-connect", "tcp/zenoh:7447"]
    depends_on:
      service:
        condition: service_healthy

  roi-worker:
    build: .
    command: ["roi-worker", "--url", "http://service:8000"]
    environment:
      SCANCLOUD_LOG_LEVEL: INFO
    depends_on:
      service:
        condition: service_healthy

volumes:
  scancloud-data:
