#!/usr/bin/env bash
# check_exit.py (the rostests' launch-prefix) turns a test program that dies after writing passing
# results into a failure, leaves a clean one alone, and every rostest uses it.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
failures() { /usr/bin/python3 -c 'import sys, rosunit.junitxml as j; r = j.read(sys.argv[1], "t"); print(r.num_failures + r.num_errors)' "$1"; }

cat >"$tmp/program.sh" <<'PROGRAM'
#!/usr/bin/env bash
# Writes passing gtest results, then ends as told ($1: ok or abort).
xml=${2#--gtest_output=xml:}
cat >"$xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="1" failures="0" errors="0" name="AllTests">
  <testsuite name="Graph" tests="1" failures="0" errors="0"><testcase name="Works" classname="Graph"/></testsuite>
</testsuites>
XML
[ "$1" = ok ] || kill -ABRT $$
PROGRAM
chmod +x "$tmp/program.sh"

"$here/check_exit.py" "$tmp/program.sh" ok "--gtest_output=xml:$tmp/ok.xml" || fail "a clean program's status changed"
[ "$(failures "$tmp/ok.xml")" = 0 ] || fail "a clean program's results got a failure"

status=0
"$here/check_exit.py" "$tmp/program.sh" abort "--gtest_output=xml:$tmp/abort.xml" 2>"$tmp/err" || status=$?
[ "$status" != 0 ] || fail "an aborted program's status is 0"
[ "$(failures "$tmp/abort.xml")" = 1 ] || fail "an aborted program's results show no failure"
grep -q "killed by signal 6" "$tmp/err" || fail "no message naming the signal: $(cat "$tmp/err")"

for test in "$here"/*.test; do
  grep -q 'launch-prefix="$(find ntk_sac)/test/ros/check_exit.py"' "$test" ||
    fail "$(basename "$test"): its <test> does not run through check_exit.py"
done
echo "check_exit: ok"
