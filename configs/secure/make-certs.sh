#!/bin/sh
# Makes a deployment's CA and one certificate per node with openssl, into ./certs (see docs/security.md).
#
#   ./make-certs.sh router.teleglove.example      # the DNS name (or IP) the clients connect to
#
# The router's certificate is valid for that name; every client certificate carries its identity as the common
# name (operator-alice, bridge, robot-paper, recorder, safety), which the router's access control list refers to.
# Keep certs/ca-key.pem offline: whoever holds it can mint identities.
set -eu
ROUTER_NAME="${1:-localhost}"
DAYS="${DAYS:-365}"
mkdir -p certs
cd certs
if [ ! -f ca.pem ]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days "$DAYS" \
    -keyout ca-key.pem -out ca.pem -subj "/CN=teleglove deployment CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign"
fi
issue() { # name, subjectAltName, extendedKeyUsage
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout "$1-key.pem" -out "$1.csr" -subj "/CN=$1"
  printf 'subjectAltName=%s\nextendedKeyUsage=%s\nbasicConstraints=CA:FALSE\n' "$2" "$3" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days "$DAYS" \
    -extfile "$1.ext" -out "$1.pem"
  rm -f "$1.csr" "$1.ext"
}
case "$ROUTER_NAME" in
  *[!0-9.]*) SAN="DNS:$ROUTER_NAME" ;;
  *) SAN="IP:$ROUTER_NAME" ;;
esac
issue router "$SAN,DNS:localhost,IP:127.0.0.1" serverAuth,clientAuth
for node in operator-alice bridge robot-paper recorder safety; do
  issue "$node" "DNS:$node" clientAuth
done
echo "certificates in $(pwd): ca.pem, router.pem and one <identity>.pem / <identity>-key.pem per node"
