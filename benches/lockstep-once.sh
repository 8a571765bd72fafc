#!/usr/bin/env bash
# One lock-step measurement, as benches/table.sh and benches/ab.sh take
# it: a server of its own on CPU 1 at SCHED_FIFO 80, the client on CPU 0
# driving STEPS steps, 1 per request, with CLIENT_OPTIONS (e.g.
# `--priority 70`); both JSON summaries written.
#
#   benches/lockstep-once.sh BIN STEPS SERVER_JSON CLIENT_JSON [CLIENT_OPTIONS...]
set -euo pipefail
bin=${1:?halfcar binary}; steps=${2:?steps}; server_json=${3:?server JSON}; client_json=${4:?client JSON}
shift 4
prefix="lockstep-once-$$"
"$bin" run --lock-step --cpu 1 --priority 80 --service-prefix "$prefix" --json --quiet > "$server_json" &
server=$!
"$bin" client --service-prefix "$prefix" --cpu 0 "$@" --json lock-step --steps "$steps" > "$client_json"
kill -TERM "$server"
wait "$server"
