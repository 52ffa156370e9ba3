# Shared by run.sh and stall.sh (sourced): the binary, the output folder, a work folder
# removed on exit with every background job, and free loopback ports.
set -euo pipefail
PIA=${1:-target/release/pia}
OUT=docs/figures/view
W=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$W"' EXIT
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
