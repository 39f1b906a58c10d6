#!/usr/bin/env sh
# Certificates of the secure Zenoh deployment (docker-compose.secure.yml, docs/security.md):
# one CA, and one certificate per role, whose common name (CN) is the subject the router's
# access control names (deploy/zenoh-router.secure.json5):
#   zenoh-router       the router's server certificate (DNS names zenoh, localhost)
#   scancloud-service  the ingest: subscribes to frames, announces events
#   cart               carts (simulated, adaptive, replays): publish frames, follow events
# Usage: deploy/make-certs.sh [OUT_DIR] [DAYS]   (default deploy/certs, 365 days; needs openssl)
set -eu
out="${1:-$(dirname "$0")/certs}"
days="${2:-365}"
mkdir -p "$out"
cd "$out"
openssl req -x509 -newkey rsa:2048 -nodes -sha256 -days "$days" \
  -keyout ca-key.pem -out ca.pem -subj "/CN=scancloud-ca" 2>/dev/null
for cn in zenoh-router scancloud-service cart; do
  openssl req -newkey rsa:2048 -nodes -sha256 -keyout "$cn-key.pem" -out "$cn.csr" \
    -subj "/CN=$cn" 2>/dev/null
  printf 'subjectAltName=DNS:zenoh,DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth,clientAuth\n' \
    > "$cn.ext"
  openssl x509 -req -sha256 -days "$days" -in "$cn.csr" -CA ca.pem -CAkey ca-key.pem \
    -CAcreateserial -out "$cn.pem" -extfile "$cn.ext" 2>/dev/null
  rm -f "$cn.csr" "$cn.ext"
done
chmod 600 ./*-key.pem
echo "certificates in $out: ca.pem, zenoh-router.pem, scancloud-service.pem, cart.pem (+ keys)"
