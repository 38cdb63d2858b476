#!/usr/bin/env bash
# ctest `pixel_study`: a two-run pixel study (test/study/pixel_study.yaml) end to end through the
# built tool: the pretrained run collects frames with its transitions, pretrains the SAC+AE critic
# (encoder included) from the critic the random-init run starts from, and trains from it; the
# report has both conditions.
# Usage: test/cli/test_pixel_study.sh path/to/ntk_sac REPOSITORY
set -uo pipefail
bin=${1:?usage: test_pixel_study.sh path/to/ntk_sac REPOSITORY}
repo=${2:?usage: test_pixel_study.sh path/to/ntk_sac REPOSITORY}
study=$repo/test/study/pixel_study.yaml
# shellcheck source-path=SCRIPTDIR source=checks.sh
source "$repo/test/cli/checks.sh"
checks_begin pixel_study

if "$bin" study run "$study" --dir "$tmp/s" --jobs 2 --threads 1 >"$tmp/run.log" 2>&1; then
  pass "study run"; else fail "study run"; cat "$tmp/run.log" >&2; cat "$tmp"/s/*/*/*/log.txt >&2; fi
runs=$tmp/s/cartpole_swingup
done_runs=$(ls "$runs"/*/seed1/done 2>/dev/null | wc -l)
[ "$done_runs" -eq 2 ] && pass "2 runs done" || fail "$done_runs runs done, expected 2"
log=$runs/sac_ae_pretrained/seed1/log.txt
grep -q "collect: 125 transitions of cartpole_swingup (1 episodes, seed 1, action repeat 8)" "$log" &&
  grep -q "collect: 126 frames 24x24" "$log" && pass "frames collected at the run's action repeat and size" ||
  fail "collect of the pixel run: $(grep collect: "$log")"

if PYTHONPATH=$repo/scripts /usr/bin/python3 - "$runs" <<'PY'
import json, sys
from safetensors_raw import read
root = sys.argv[1]
start, start_meta = read(f"{root}/sac_ae_pretrained/seed1/critic_start.safetensors")
init, _ = read(f"{root}/sac_ae/seed1/train/critic_init.safetensors")
pre, pre_meta = read(f"{root}/sac_ae_pretrained/seed1/critic_pretrained.safetensors")
used, _ = read(f"{root}/sac_ae_pretrained/seed1/train/critic_init.safetensors")
assert start == init, "the pretraining did not start from the random-init run's critic"
for meta in (start_meta, pre_meta):
    assert meta["format"] == "ntk_sac.pixel_critic" and meta["image_size"] == "24", meta
for name in ("encoder.convs.0.weight", "encoder.fc.weight", "Q1.trunk.0.weight"):
    assert pre[name] != start[name], f"{name} not pretrained"
assert used == pre, "the pretrained run did not train from the pretrained critic"
pj = json.load(open(f"{root}/sac_ae_pretrained/seed1/pretrain.json"))
assert pj["status"] == "done", pj["status"]
PY
then pass "paired start, pixel critic files, encoder pretrained, pretrained critic used"; else
  fail "critic files of the pixel study"; fi

if "$bin" study report "$tmp/s" >"$tmp/report.log" 2>&1 &&
  grep -q "^cartpole_swingup,sac_ae_pretrained," "$tmp/s/report/summary.csv" &&
  grep -q "^cartpole_swingup,sac_ae," "$tmp/s/report/summary.csv"; then
  pass "report with both conditions"; else fail "study report"; cat "$tmp/report.log" >&2; fi
# 60 agent steps at action repeat 8: the report's steps are the 480 environment steps.
grep -q "^cartpole_swingup,sac_ae,480," "$tmp/s/report/curves.csv" &&
  pass "curves in environment steps (agent steps x action repeat)" ||
  fail "curves.csv steps: $(cut -d, -f1-3 "$tmp/s/report/curves.csv" | tr '\n' ' ')"

checks_end
