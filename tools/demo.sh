#!/usr/bin/env bash
# make demo: the bundled simulator (tilted hexacopter) and the daemon flying the paper's
# scenario B over MAVLink in lockstep (deterministic: the same summary on any machine,
# however busy); leaves the flight's log, figures and summary in out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
OUT=${OUT:-out/demo}
SPEED=${SPEED:-4}
INSTANCE=${INSTANCE:-0}  # above 9, PX4's instances all send to 14549: API_PORT=... gives this one its own
mkdir -p "$OUT"
rm -f "$OUT/sim.tlog"
$BIN/vtol-check configs/scenarios/paper_sim_b.yaml
$BIN/vtol-sim serve --vehicle configs/vehicles/hexa_tilt20.yaml --instance "$INSTANCE" ${API_PORT:+--api-remote-port "$API_PORT"} \
    --speed-factor "$SPEED" --lockstep --tlog "$OUT/sim.tlog" --mcap "$OUT/sim.mcap" > "$OUT/sim.log" 2>&1 &
SIM=$!
trap 'kill -INT $SIM 2>/dev/null || true; wait $SIM 2>/dev/null || true' EXIT
# wait for its start-up line (its kernels compile first: a minute or more on a slow machine with no numba cache)
for _ in $(seq 1 600); do grep -q "vtol-sim serve:" "$OUT/sim.log" && break; sleep 0.5; done
head -1 "$OUT/sim.log"
# the port the simulator's API link sends to, from its start-up line ("API udp HOST:P -> HOST:PORT,")
PORT=$(head -1 "$OUT/sim.log" | sed -n 's/.*API udp [0-9.]*:[0-9]* -> [0-9.]*:\([0-9]*\),.*/\1/p')
if [ -z "$PORT" ]; then echo "demo: the simulator did not start: $(tail -3 "$OUT/sim.log")" >&2; exit 1; fi
set +e
$BIN/offboard-vtol fly configs/scenarios/paper_sim_b.yaml --connect "udpin:127.0.0.1:$PORT" \
    --log-dir "$OUT/flight" --busy-poll-us 2000 ${DURATION:+--duration "$DURATION"}
rc=$?
set -e
kill -INT $SIM; wait $SIM || true
trap - EXIT
tail -1 "$OUT/sim.log"
echo "simulator log: $OUT/sim.log, its MAVLink log: $OUT/sim.tlog, its ground truth: $OUT/sim.mcap"
echo "flight: logs $OUT/flight/flight.mcap (Foxglove) and $OUT/flight/flight.tlog, figures $OUT/flight/figures/, summary $OUT/flight/summary.json"
[ -f "$OUT/flight/summary.json" ] && python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print('summary:', {k: d[k] for k in ('status', 't_end_s', 'max_ex_after_5s_m', 'theta_v_at_21s_deg', 'max_theta_c_deg', 'mean_theta_v_30_40s_deg')})" "$OUT/flight/summary.json"
exit $rc
