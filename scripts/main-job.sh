#!/usr/bin/env bash
# The main job's run on the simulator, with programs already built (scripts/demo.sh builds
# them and calls this; the sim-label test main_job runs it on the test build):
#
#   1. starts gonio-sim and goniod (each in its own folder, on free ports);
#   2. calibrates the instrument through goniod (`gonioctl calibrate`), acting as the operator:
#      each mount the daemon asks for (chessboard, mirror, white standard, sample) is made on
#      the simulator's control socket, then `gonioctl continue`;
#   3. runs a short adaptive sweep of the sample (`gonioctl submit --wait`);
#   4. fits the run (`gonioctl fit`) and prints the fitted parameters beside the simulator's
#      ground truth, how long each step took, and where the store, the samples and the fit are.
#
#   bash scripts/main-job.sh --bin DIR --out DIR [--time-scale S] [--margin-pct P]
#                            [--camera-timeout-ms T] [--first-step N --steps M]
#
# --bin holds gonio-sim, goniod and gonioctl; everything the job writes goes to --out,
# emptied first (a folder that is not empty is emptied only if an earlier run of this script
# made it: it holds the file .gonio-main-job). The time scale defaults to 20 simulated seconds per second.
# --camera-timeout-ms replaces the example's frame timeout (1000 ms): a sanitiser build's
# simulator renders a full frame in more than that.
# It exits with status 3 when a fitted parameter misses the simulator's truth by more than
# P % of the truth (default 0.05 %; the job's errors were 0.015 % and less when this margin
# was set), and with the failing step's status when anything else fails. It prints each
# parameter's statistical, systematic and total standard errors (docs/fitting.md) and z, the
# error in total standard errors. The sim-label test e2e_main_job_sim_test runs it.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin=""
out=""
time_scale=20
margin_pct=0.05
camera_timeout_ms=""
step=0
steps=5
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --time-scale) time_scale="$2"; shift 2 ;;
    --margin-pct) margin_pct="$2"; shift 2 ;;
    --camera-timeout-ms) camera_timeout_ms="$2"; shift 2 ;;
    --first-step) step=$(($2 - 1)); shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    *) echo "main-job.sh: unknown argument '$1' (see the comment at the top)" >&2; exit 64 ;;
  esac
done
if [ -z "$bin" ] || [ -z "$out" ]; then
  echo "main-job.sh: --bin DIR and --out DIR are required" >&2
  exit 64
fi
plan="$root/examples/plans/demo-glossy.toml"

# The simulated sample: the truth the fit is compared with.
truth_rho=0.05
truth_ks=0.2
truth_alpha=0.2

logs="$out/logs"
say() { step=$((step + 1)); echo "[$step/$steps] $*"; }

if { [ -e "$out" ] && [ ! -d "$out" ]; } ||
   { [ -d "$out" ] && [ -n "$(ls -A "$out")" ] && [ ! -f "$out/.gonio-main-job" ]; }; then
  echo "main-job.sh: --out $out is not empty and was not made by this script; give another folder" >&2
  exit 64
fi
rm -rf "$out"
mkdir -p "$out/sim" "$out/goniod" "$logs"
touch "$out/.gonio-main-job"
sim_pid=""
daemon_pid=""
cleanup() {
  for pid in "$daemon_pid" "$sim_pid"; do
    if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
      kill -TERM "$pid"
      wait "$pid" 2>/dev/null || true
    fi
  done
}
trap cleanup EXIT
trap 'exit 143' TERM INT

now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
t_start="$(now)"

# wait_for FILE PID LOG: until FILE exists, failing with LOG when PID dies or 60 s pass.
wait_for() {
  for _ in $(seq 1 1200); do
    [ -f "$1" ] && return 0
    kill -0 "$2" 2>/dev/null || { echo "it stopped:"; cat "$3"; exit 1; }
    sleep 0.05
  done
  echo "$1 did not appear within 60 s:"
  cat "$3"
  exit 1
}

say "gonio-sim: the reference instrument with a glossy sample (time scale $time_scale)"
{
  cat "$root/examples/ref4-sim.toml"
  cat <<EOF

# ---- the main job's sample and boards (scripts/demo.sh) ----
[sim.camera]
model = "lambert+ggx"
[sim.camera.params]
"lambert.rho" = $truth_rho
"ggx.ks" = $truth_ks
"ggx.alpha" = $truth_alpha
# gonio-sim mounts one chessboard at a time: the large board serves both board steps.
[sim.camera.target]
squares_x = 15
squares_y = 12
square_m = 0.005
plate_m = 0.1
EOF
} | sed -e 's/^warmup_s = 30.0/warmup_s = 1.0/' \
        -e "s/^timeout_ms = 1000\$/timeout_ms = ${camera_timeout_ms:-1000}/" > "$out/sim.toml"
"$bin/gonio-sim" --config "$out/sim.toml" --state-dir "$out/sim" \
  --time-scale "$time_scale" > "$out/sim.log" 2>&1 &
sim_pid=$!
wait_for "$out/sim/instrument.toml" "$sim_pid" "$out/sim.log"

say "goniod (log: $out/goniod.log)"
cat > "$out/goniod.toml" <<EOF
[daemon]
instrument = "$out/sim/instrument.toml"
instrument_name = "ref4-sim"
state_dir = "$out/goniod"
port = 0
[daemon.calibration]
board = { squares_x = 15, squares_y = 12, square_mm = 5 }
large_board = { squares_x = 15, squares_y = 12, square_mm = 5 }
EOF
"$bin/goniod" --config "$out/goniod.toml" > "$out/goniod.log" 2>&1 &
daemon_pid=$!
wait_for "$out/goniod/endpoint" "$daemon_pid" "$out/goniod.log"
ctl() { "$bin/gonioctl" --state-dir "$out/goniod" "$@"; }
echo "      listening at $(cat "$out/goniod/endpoint")"

# One line to the simulator's control socket (what an operator's hands do in the lab).
sim_control() {
  python3 - "$out/sim/control.sock" "$1" <<'PY'
import socket, sys
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(sys.argv[1])
s.sendall((sys.argv[2] + "\n").encode())
reply = b""
while not reply.endswith(b"\n"):
    chunk = s.recv(4096)
    if not chunk:
        break
    reply += chunk
print(reply.decode().strip())
PY
}

# status --json's field: state, waiting.id, waiting.what, calibration.
status_field() {
  local json=""
  for _ in 1 2 3 4 5; do
    json="$(ctl status --json 2> "$logs/status.err")" && break
    json=""
    sleep 0.2
  done
  if [ -z "$json" ]; then
    { echo "gonioctl status failed five times: $(cat "$logs/status.err")"
      tail -n 20 "$out/goniod.log"; } >&2
    exit 1
  fi
  printf '%s' "$json" | python3 -c '
import json, sys
s = json.load(sys.stdin)
keys = sys.argv[1].split(".")
for k in keys:
    s = s.get(k) if isinstance(s, dict) else None
print("" if s is None else s)' "$1"
}

for _ in $(seq 1 600); do
  [ "$(status_field state)" = "idle" ] && [ "$(status_field homed)" = "True" ] && break
  sleep 0.2
done

say "calibrating: geometric, sensor and white reference, as the operator (docs/calibration.md)"
t_cal="$(now)"
ctl calibrate
answered=""
mounts=""
deadline=$((SECONDS + 900))
while :; do
  if [ "$SECONDS" -gt "$deadline" ]; then
    echo "the calibration did not end within 900 s:"
    tail -n 20 "$out/goniod.log"
    exit 1
  fi
  state="$(status_field state)"
  id="$(status_field waiting.id)"
  if [ -n "$id" ] && [ "$id" != "$answered" ]; then
    what="$(status_field waiting.what)"
    case "$what" in
      mount:mirror) material=mirror ;;
      mount:white_standard) material=white ;;
      mount:sample) material=sample ;;
      *) material=target ;;
    esac
    sim_control "camera material $material" > /dev/null
    mounts="${mounts:+$mounts, }$material"
    ctl continue "$id" > /dev/null
    answered="$id"
  elif [ "$state" != "calibrating" ] && [ -z "$id" ]; then
    break
  fi
  sleep 0.2
done
calibration="$(status_field calibration)"
if [ -z "$calibration" ]; then
  echo "the calibration did not complete:"
  tail -n 20 "$out/goniod.log"
  exit 1
fi
echo "      calibrated in $(since "$t_cal") s (mounted: $mounts): $calibration"

say "the sweep: $(basename "$plan") (docs/plan.md)"
ctl check "$plan" --config "$out/sim/instrument.toml" > "$logs/check.txt"
t_run="$(now)"
ctl --json submit --wait "$plan" > "$out/submit.json"
run="$(python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))["run"]
print(r["id"] if isinstance(r, dict) else r)' "$out/submit.json")"
echo "      run $run finished in $(since "$t_run") s ($(grep -m1 '^targets:' "$logs/check.txt"))"
ctl show "$run" > "$logs/run.txt"

say "the samples and the fit"
ctl export "$run" --format csv -o "$out/samples.csv"
t_fit="$(now)"
ctl fit "$run" --model lambert+ggx --json > "$out/fit.json"
echo "      fitted in $(since "$t_fit") s"
fit_ok=0
python3 - "$out/fit.json" "$out/samples.csv" "$truth_rho" "$truth_ks" "$truth_alpha" \
  "$margin_pct" <<'PY' || fit_ok=$?
import json, sys
margin = float(sys.argv[6])
fit = json.load(open(sys.argv[1]))
fit = fit.get("fit", fit)
rows = sum(1 for line in open(sys.argv[2]) if line.strip() and not line.startswith("#")) - 1
truth = {"lambert.rho": float(sys.argv[3]), "ggx.ks": float(sys.argv[4]),
         "ggx.alpha": float(sys.argv[5])}
print(f"   {rows} samples; model {fit['model']}, termination {fit.get('termination', '?')}")
# The standard errors: statistical (the samples' noise), systematic (the radiometric scale's
# error, common to every sample) and their total; z = error / total.
print(f"   {'parameter':<14}{'fitted':>12}{'truth':>8}{'error':>9}{'± stat':>10}{'± sys':>10}"
      f"{'± total':>10}{'z':>7}")
for name, value in fit["params"].items():
    t = truth.get(name)
    cells = [fit.get(k, {}).get(name) for k in ("stderr", "stderr_systematic", "stderr_total")]
    e = "" if t is None else f"{100 * (value - t) / t:+.3f} %"
    ts = "" if t is None else f"{t:g}"
    es = "".join(f"{'' if c is None else format(c, '.2g'):>10}" for c in cells)
    z = "" if t is None or not cells[2] else f"{(value - t) / cells[2]:+.1f}"
    print(f"   {name:<14}{value:>12.6g}{ts:>8}{e:>9}{es}{z:>7}")
m = fit.get("metrics", {})
print(f"   rmse {m.get('rmse', float('nan')):.3g} sr⁻¹, log rmse {m.get('log_rmse', float('nan')):.3g}")
missed = [f"{name} {100 * (fit['params'].get(name, float('nan')) - t) / t:+.3f} %"
          for name, t in truth.items()
          if not abs(100 * (fit["params"].get(name, float("nan")) - t) / t) <= margin]
total = fit.get("stderr_total", {})
uncovered = [f"{name} z = {(fit['params'][name] - t) / total[name]:+.1f}"
             for name, t in truth.items()
             if total.get(name) and not abs(fit["params"][name] - t) <= 4 * total[name]]
# Beyond 4 total standard errors is said, not failed: the daemon's white reference does not
# yet count the flat field's and the lamp drift's share of C's error (issue 15's note).
if uncovered:
    print(f"   note: the truth lies beyond 4 total standard errors: {', '.join(uncovered)}")
if missed:
    print(f"   the fit misses the truth by more than {margin:g} %: {', '.join(missed)}")
    sys.exit(3)
print(f"   every parameter within {margin:g} % of the truth")
PY

echo "done: the main job in $(since "$t_start") s"
echo "   store:       $out/goniod/gonio.sqlite (gonio-fit --store ... --run $run reads it too)"
echo "   samples:     $out/samples.csv"
echo "   fit:         $out/fit.json"
echo "   calibration: $out/goniod/calibration/calibration.json"
echo "   logs:        $out/goniod.log, $out/sim.log, $logs/ (check, run)"
exit "$fit_ok"
