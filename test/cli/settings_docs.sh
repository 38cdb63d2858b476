#!/usr/bin/env bash
# The settings table's copies in the repository are what the table prints: docs/settings.md
# (`ntk_sac settings --format markdown`) and config/agent.yaml (`--format ros`).
# Usage: settings_docs.sh NTK_SAC_BINARY REPOSITORY
set -euo pipefail
tool=$1 repo=$2
between() { sed -n "/$2/,/$3/p" "$1" | sed '1d;$d'; }
status=0
if ! diff -u <("$tool" settings --format markdown) \
  <(between "$repo/docs/settings.md" '^<!-- settings -->$' '^<!-- settings end -->$'); then
  echo "docs/settings.md differs from 'ntk_sac settings --format markdown'" >&2
  status=1
fi
if ! diff -u <("$tool" settings --format ros) \
  <(between "$repo/config/agent.yaml" '^# --- settings$' '^# --- settings end$'); then
  echo "config/agent.yaml differs from 'ntk_sac settings --format ros'" >&2
  status=1
fi
[ $status -eq 0 ] && echo "settings docs: docs/settings.md and config/agent.yaml match the table"
exit $status
