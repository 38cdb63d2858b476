# shellcheck shell=bash
# Sourced by the test scripts: `checks_begin NAME` makes $tmp (removed on exit) and the counter;
# pass and fail record one check each; checks_end prints the verdict and exits 1 on any failure.
checks_begin() {
  checks_name=$1
  tmp=$(mktemp -d "/tmp/ntk_sac_$1.XXXXXX")
  trap 'rm -rf "$tmp"' EXIT
  failures=0
}
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }
checks_end() {
  if [ "$failures" -eq 0 ]; then echo "$checks_name: all checks passed"; else
    echo "$checks_name: $failures failure(s)" >&2; fi
  exit $((failures > 0))
}
