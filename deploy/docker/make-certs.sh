#!/usr/bin/env bash
# Makes the TLS material of a secured cluster with openssl: a certificate authority and one key
# and certificate per service, signed by it.
#
#   deploy/docker/make-certs.sh [OUT_DIR]        # default deploy/docker/certs
#
# OUT_DIR/ca.pem (the authority every service trusts), and NAME.key / NAME.pem for
#   automaton, learner, actor (one certificate all actors share) and client (for query clients
#   such as deploy/python/automaton_client.py).
# Each certificate's common name is the service name: zenoh's access control
# (deploy/zenoh/secure.json5, `cert_common_names`) tells the roles apart by it; its subject
# alternative names are the service name, localhost and 127.0.0.1, so clients verify the host
# they connect to. deploy/docker-compose.yml mounts ca.pem and each role's NAME.pem / NAME.key
# as /certs/ca.pem, /certs/self.pem, /certs/self.key of that role's containers.
# The CA key is deleted once the certificates are signed unless KEEP_CA_KEY=1.
set -euo pipefail
out=${1:-$(cd "$(dirname "$0")" && pwd)/certs}
command -v openssl >/dev/null || { echo "make-certs.sh: openssl is needed (apt-get install openssl)" >&2; exit 2; }
mkdir -p "$out"
cd "$out"
days=825
openssl req -x509 -newkey rsa:3072 -nodes -sha256 -days "$days" \
  -keyout ca.key -out ca.pem -subj "/CN=platoltl-ca" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
for name in automaton learner actor client; do
  openssl req -newkey rsa:3072 -nodes -sha256 -keyout "$name.key" -out "$name.csr" -subj "/CN=$name" 2>/dev/null
  cat >"$name.ext" <<EOF
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature,keyEncipherment
extendedKeyUsage=serverAuth,clientAuth
subjectAltName=DNS:$name,DNS:localhost,IP:127.0.0.1
EOF
  openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca.key -CAcreateserial -sha256 \
    -days "$days" -extfile "$name.ext" -out "$name.pem" 2>/dev/null
  rm -f "$name.csr" "$name.ext"
  # rustls reads PKCS#8 keys.
  openssl pkcs8 -topk8 -nocrypt -in "$name.key" -out "$name.key.p8" && mv "$name.key.p8" "$name.key"
  chmod 0600 "$name.key"
done
rm -f ca.srl
[ "${KEEP_CA_KEY:-0}" = 1 ] || rm -f ca.key
echo "make-certs.sh: CA and certificates for automaton, learner, actor, client in $out"
