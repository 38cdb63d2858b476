#!/usr/bin/env bash
# ctest `fourier_study`: a two-run study of Fourier-feature critics (test/study/fourier_study.yaml)
# end to end through the built tool: both runs finish, the pretrained run starts from the critic
# the other run started from, the critic files carry the Fourier architecture (and the pretrained
# one differs from its start), the report has both conditions. Then bad Fourier settings in a
# study file are refused before any run starts.
# Usage: test/cli/test_fourier_study.sh path/to/ntk_sac REPOSITORY
set -uo pipefail
bin=${1:?usage: test_fourier_study.sh path/to/ntk_sac REPOSITORY}
repo=${2:?usage: test_fourier_study.sh path/to/ntk_sac REPOSITORY}
study=$repo/test/study/fourier_study.yaml
# shellcheck source-path=SCRIPTDIR source=checks.sh
source "$repo/test/cli/checks.sh"
checks_begin fourier_study

if "$bin" study run "$study" --dir "$tmp/s" --jobs 2 --threads 1 >"$tmp/run.log" 2>&1; then
  pass "study run"; else fail "study run"; cat "$tmp/run.log" >&2; cat "$tmp"/s/*/*/*/log.txt >&2; fi
runs=$tmp/s/cartpole_balance
done_runs=$(ls "$runs"/*/seed1/done 2>/dev/null | wc -l)
[ "$done_runs" -eq 2 ] && pass "2 runs done" || fail "$done_runs runs done, expected 2"
grep -q "^critic_features: lff" "$runs/ffn/seed1/train/config.yaml" &&
  grep -q "^fourier_scale: 0.01" "$runs/ffn_pretrained/seed1/train/config.yaml" &&
  pass "config.yaml records the Fourier settings" || fail "config.yaml without the Fourier settings"

if PYTHONPATH=$repo/scripts /usr/bin/python3 - "$runs" <<'PY'
import json, sys
from safetensors_raw import read
root = sys.argv[1]
start, start_meta = read(f"{root}/ffn_pretrained/seed1/critic_start.safetensors")
init, init_meta = read(f"{root}/ffn/seed1/train/critic_init.safetensors")
pre, pre_meta = read(f"{root}/ffn_pretrained/seed1/critic_pretrained.safetensors")
used, _ = read(f"{root}/ffn_pretrained/seed1/train/critic_init.safetensors")
assert start == init, "the pretraining did not start from the random-init run's critic"
for meta in (start_meta, init_meta, pre_meta):
    assert meta["features"] == "lff" and meta["fourier_width"] == "40", meta
assert "Q1.fourier.linear.weight" in pre and "Q2.fourier.linear.bias" in pre, sorted(pre)
assert pre["Q1.fourier.linear.weight"] != start["Q1.fourier.linear.weight"], "W not pretrained"
assert used == pre, "the pretrained run did not train from the pretrained critic"
pj = json.load(open(f"{root}/ffn_pretrained/seed1/pretrain.json"))
assert pj["status"] == "done", pj["status"]
PY
then pass "paired start, Fourier metadata and tensors, pretrained critic used"; else
  fail "critic files of the Fourier study"; fi

if "$bin" study report "$tmp/s" >"$tmp/report.log" 2>&1 &&
  grep -q "ffn_pretrained" "$tmp/s/report/summary.csv" && grep -q "^cartpole_balance,ffn," "$tmp/s/report/summary.csv"; then
  pass "report with both conditions"; else fail "study report"; cat "$tmp/report.log" >&2; fi

# Bad Fourier settings: refused with the setting named, before any run directory exists.
expect_refused() {  # name, sed expression on the study file, fragment of the error
  sed "$2" "$study" >"$tmp/$1.yaml"
  if "$bin" study run "$tmp/$1.yaml" --dir "$tmp/$1" >"$tmp/$1.log" 2>&1; then
    fail "$1: accepted"
  elif grep -q "$3" "$tmp/$1.log" && [ ! -e "$tmp/$1/cartpole_balance" ]; then
    pass "$1 refused: $(grep -o "$3.*" "$tmp/$1.log" | head -c 100)"
  else
    fail "$1: no error naming '$3'"; cat "$tmp/$1.log" >&2
  fi
}
expect_refused zero_scale 's/fourier_scale: 0.01/fourier_scale: 0/' "fourier_scale: must be positive"
expect_refused negative_width 's/fourier_width: 40/fourier_width: -40/' "fourier_width: must be >= 0"
expect_refused no_preset 's/  fourier_scale: 0.01//' "no FFN scale for task 'cartpole_balance'"
expect_refused bad_kind 's/critic_features: lff/critic_features: fourier/' "expected none, lff or rff"

checks_end
