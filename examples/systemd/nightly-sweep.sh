#!/bin/sh
# A scheduled sweep: submits PLAN to goniod, follows the run until it ends and exits with
# gonioctl's exit code (docs/gonioctl.md): 0 the run finished, 1 goniod refused the plan,
# 3 the run was aborted, 4 the instrument faulted, 5 goniod could not be reached, 2 a bad
# command line. Run by gonio-sweep.service; usable from cron just as well.
#
#   nightly-sweep.sh PLAN.toml [more gonioctl submit options, e.g. --allow-uncalibrated]
#
# gonioctl finds the daemon through GONIOD_STATE_DIR (default /var/lib/goniod): its endpoint
# and token files. GONIOCTL names the program (default: gonioctl on the PATH).
set -u

if [ $# -lt 1 ]; then
  echo "usage: nightly-sweep.sh PLAN.toml [gonioctl submit options]" >&2
  exit 2
fi
plan=$1
shift
gonioctl=${GONIOCTL:-gonioctl}
GONIOD_STATE_DIR=${GONIOD_STATE_DIR:-/var/lib/goniod}
export GONIOD_STATE_DIR

echo "nightly-sweep: $(date -u +%Y-%m-%dT%H:%M:%SZ) submitting $plan to goniod ($GONIOD_STATE_DIR)"
"$gonioctl" submit --wait "$plan" "$@"
status=$?
case $status in
  0) what="the run finished" ;;
  1) what="goniod refused the request" ;;
  2) what="bad command line" ;;
  3) what="the run was aborted" ;;
  4) what="the instrument faulted" ;;
  5) what="goniod could not be reached" ;;
  *) what="gonioctl failed" ;;
esac
echo "nightly-sweep: $(date -u +%Y-%m-%dT%H:%M:%SZ) $plan: $what (exit $status)"
exit "$status"
