# TLS and access control on the Zenoh side, over docker-compose.yml:
#   deploy/make-certs.sh
#   docker compose -f docker-compose.yml -f docker-compose.secure.yml up --build
# The router (deploy/zenoh-router.secure.json5) listens on tls/ only, asks every session for a
# certificate of the ScanCloud CA (mutual TLS), and lets the certificate's common name decide:
# `cart` may publish A-scan frames and follow events, `scancloud-service` may subscribe to the
# frames and announce events; nothing else passes. docs/security.md says what this guarantees.
x-cart-tls: &cart-tls
  SCANCLOUD_ZENOH_TLS_ROOT_CA: /certs/ca.pem
  SCANCLOUD_ZENOH_TLS_CERTIFICATE: /certs/cart.pem
  SCANCLOUD_ZENOH_TLS_PRIVATE_KEY: /certs/cart-key.pem

services:
  zenoh:
    volumes:
      - ./deploy/zenoh-router.secure.json5:/etc/zenoh/router.json5:ro
      - ./deploy/certs:/certs:ro

  service:
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data",
              "--zenoh-listen", "", "--zenoh-connect", "tls/zenoh:7447"]
    environment:
      SCANCLOUD_ZENOH_TLS_ROOT_CA: /certs/ca.pem
      SCANCLOUD_ZENOH_TLS_CERTIFICATE: /certs/scancloud-service.pem
      SCANCLOUD_ZENOH_TLS_PRIVATE_KEY: /certs/scancloud-service-key.pem
    volumes:
      - ./deploy/certs:/certs:ro

  simulator:
    command: ["simulate", "--survey", "compose-lawnmower", "--url", "http://service:8000",
              "--zenoh-connect", "tls/zenoh:7447"]
    environment: *cart-tls
    volumes:
      - ./deploy/certs:/certs:ro

  adaptive-cart:
    command: ["cart", "--survey", "compose-adaptive", "--url", "http://service:8000",
              "--policy-url", "http://policy:8100", "--zenoh-connect", "tls/zenoh:7447"]
    environment: *cart-tls
    volumes:
      - ./deploy/certs:/certs:ro
