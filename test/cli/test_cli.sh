#!/usr/bin/env bash
# ctest `cli`: the built `ntk_sac` binary as a user drives it. Exit statuses (0 done, 1 failed
# during the work, 2 usage error, 130 interrupted), --json outputs and their keys, the preset
# precedence (flag over preset over default), SIGINT on collect (a bag rosbag reads) and on train
# (the same command resumes and finishes), a write failure reported, outputs checked before work,
# a damaged run directory (a cut row, an absurd step count) refused on resume, named.
# Usage: test/cli/test_cli.sh path/to/ntk_sac
set -uo pipefail
bin=${1:?usage: test_cli.sh path/to/ntk_sac}
tmp=$(mktemp -d /tmp/ntk_sac_cli_test.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }

# expect_status STATUS DESCRIPTION -- COMMAND...: runs it, output in $tmp/out and $tmp/err.
expect_status() {
  local want=$1 what=$2
  shift 3
  "$@" >"$tmp/out" 2>"$tmp/err"
  local got=$?
  if [ "$got" -eq "$want" ]; then pass "$what (exit $got)"; else
    fail "$what: exit $got, expected $want"; sed 's/^/  stderr: /' "$tmp/err" | tail -5 >&2
  fi
}

# json_check FILE PYTHON-EXPRESSION DESCRIPTION: the expression over `j` (the parsed file) is true.
json_check() {
  if /usr/bin/python3 -c "import json, sys; j = json.load(open(sys.argv[1])); sys.exit(0 if ($2) else 1)" "$1"; then
    pass "$3"
  else
    fail "$3: $(head -c 400 "$1")"
  fi
}

# wait_for CONDITION SECONDS: polls a shell condition every 0.05 s.
wait_for() {
  local end=$((SECONDS + $2))
  until eval "$1"; do
    [ $SECONDS -lt $end ] || return 1
    sleep 0.05
  done
}

# ---- exit statuses ------------------------------------------------------------------------------
expect_status 0 "--help" -- "$bin" --help
expect_status 2 "no subcommand" -- "$bin"
expect_status 2 "unknown option" -- "$bin" tasks --no-such-option
expect_status 2 "missing required option" -- "$bin" rollout
expect_status 2 "unknown task" -- "$bin" rollout --task no_such_task
grep -q "no_such_task" "$tmp/err" || fail "unknown task: the message does not name it"

# ---- --json outputs -----------------------------------------------------------------------------
expect_status 0 "tasks --json" -- "$bin" tasks --json
cp "$tmp/out" "$tmp/tasks.json"
json_check "$tmp/tasks.json" "all(k in t for t in j for k in ('name', 'obs_dim', 'action_dim', 'control_timestep', 'episode_steps')) and any(t['name'] == 'cartpole_swingup' for t in j)" \
  "tasks --json: every task with its documented keys"
expect_status 0 "rollout --json" -- "$bin" rollout --task cartpole_swingup --episodes 2 --seed 3 --json
cp "$tmp/out" "$tmp/rollout.json"
json_check "$tmp/rollout.json" "len(j['returns']) == 2 and all(k in j for k in ('mean', 'std', 'lengths', 'agent_steps_per_second'))" \
  "rollout --json: returns of 2 episodes, mean, std"

# ---- collect, then a bag rosbag reads -----------------------------------------------------------
bag=$tmp/experience.bag
expect_status 0 "collect 2 episodes" -- "$bin" collect --task cartpole_swingup --episodes 2 --seed 1 --out "$bag"
if rosbag info "$bag" >"$tmp/info" 2>&1 && grep -q "ntk_sac/Transition" "$tmp/info"; then
  pass "collect: rosbag info reads the bag"
else fail "collect: rosbag info: $(cat "$tmp/info")"; fi
expect_status 2 "collect into a missing directory" -- "$bin" collect --task cartpole_swingup --episodes 1 --out "$tmp/missing/x.bag"

# A write failure (file size limit; SIGXFSZ ignored, so the write itself fails) is reported.
(
  trap '' XFSZ
  ulimit -f 64
  exec "$bin" collect --task cartpole_swingup --episodes 20 --out "$tmp/limited.bag"
) >"$tmp/out" 2>"$tmp/err"
status=$?
if [ $status -eq 1 ] && grep -q "cannot" "$tmp/err"; then pass "collect: a write failure is exit 1 with a message"
else fail "collect under a 64 KiB file limit: exit $status, $(cat "$tmp/err")"; fi

# ---- pretrain: --json, steps per head, precedence -----------------------------------------------
# A preset of our own for cartpole_swingup: lr and a differ from the defaults.
mkdir -p "$tmp/config/tasks"
printf 'pretrain:\n  lr: 7.0e-9\n  a: 3\n  epochs: 2\n' >"$tmp/config/tasks/cartpole_swingup.yaml"
pretrain() { NTK_SAC_CONFIG_DIR=$tmp/config "$bin" pretrain --bag "$bag" --hidden 32,32 --batch 256 --probe-n 8 --json "$@"; }
expect_status 0 "pretrain from the preset" -- pretrain --out "$tmp/preset.safetensors"
cp "$tmp/out" "$tmp/preset.json"
json_check "$tmp/preset.json" "j['status'] == 'done' and all(k in j for k in ('config', 'pairs', 'steps', 'steps_per_head', 'seconds', 'checkpoint', 'before', 'after', 'history')) and len(j['before']) == 2" \
  "pretrain --json: the documented keys"
json_check "$tmp/preset.json" "j['config']['lr'] == 7e-9 and j['config']['a'] == 3 and j['config']['epochs'] == 2 and j['config']['mu'] == 1e-4" \
  "pretrain: the preset over the defaults"
json_check "$tmp/preset.json" "j['steps_per_head'] == 2 * -(-j['pairs'] // 256) and j['steps'] == 2 * j['steps_per_head']" \
  "pretrain: steps per head = epochs x ceil(pairs / batch)"
json_check "$tmp/preset.json" "j['probe'].startswith('random 8 of ') and j['probe'].endswith(' transitions (seed 0)') and j['config']['probe_seed'] == 0" \
  "pretrain: the NTK probe is sampled across the experience by default, and says so"
expect_status 0 "pretrain --probe-seed -1" -- pretrain --epochs 0 --probe-seed -1 --out "$tmp/first.safetensors"
json_check "$tmp/out" "j['probe'].startswith('first 8 of ') and j['config']['probe_seed'] == -1" \
  "pretrain --probe-seed -1: the first transitions, as stated"
expect_status 0 "pretrain with --lr and --a 0" -- pretrain --lr 2e-9 --a 0 --out "$tmp/flags.safetensors"
cp "$tmp/out" "$tmp/flags.json"
json_check "$tmp/flags.json" "j['config']['lr'] == 2e-9 and j['config']['a'] == 0 and j['config']['epochs'] == 2" \
  "pretrain: flags (0 included) over the preset"
expect_status 0 "pretrain --no-preset" -- pretrain --no-preset --epochs 1 --lr 1e-9 --out "$tmp/nopreset.safetensors"
cp "$tmp/out" "$tmp/nopreset.json"
json_check "$tmp/nopreset.json" "j['config']['a'] == 1 and j['config']['lr'] == 1e-9" "pretrain --no-preset: the defaults"
printf 'pretrain:\n  lamda: 1\n' >"$tmp/config/tasks/cartpole_swingup.yaml"
expect_status 2 "pretrain with a broken preset" -- pretrain --out "$tmp/broken.safetensors"
grep -q "cartpole_swingup.yaml" "$tmp/err" || fail "broken preset: the message does not name the file"
expect_status 1 "pretrain that diverges" -- "$bin" pretrain --bag "$bag" --hidden 32,32 --batch 256 --epochs 1 --lr 1e30 --mu 1e-2 --out "$tmp/diverged.safetensors"
grep -q "diverged" "$tmp/err" || fail "diverged pretrain: no message"

# ---- ntk: --json, outputs checked before the work -----------------------------------------------
expect_status 0 "ntk --json --png --csv" -- "$bin" ntk --critic "$tmp/preset.safetensors" --bag "$bag" --n 8 --json --png "$tmp/K.png" --csv "$tmp/K.csv"
cp "$tmp/out" "$tmp/ntk.json"
json_check "$tmp/ntk.json" "j['n'] == 8 and all(k in j for k in ('mean_diagonal', 'mean_abs_off_diagonal', 'ratio', 'effective_rank', 'critic', 'head'))" \
  "ntk --json: the documented keys"
json_check "$tmp/ntk.json" "j['probe'] == json.load(open('$tmp/preset.json'))['probe']" \
  "ntk: the same default probe as pretrain's"
[ -s "$tmp/K.png" ] && [ "$(wc -l <"$tmp/K.csv")" -eq 8 ] && pass "ntk wrote the PNG and an 8-row CSV" || fail "ntk outputs"
expect_status 2 "ntk --png into a missing directory" -- "$bin" ntk --critic "$tmp/preset.safetensors" --bag "$bag" --png "$tmp/missing/K.png"
grep -q -- "--png" "$tmp/err" || fail "ntk --png: the message does not name the option"
expect_status 2 "ntk --csv into a missing directory" -- "$bin" ntk --critic "$tmp/preset.safetensors" --bag "$bag" --csv "$tmp/missing/K.csv"
# ---- input files: only regular files, and a critic only with a bag of its task -----------------
mkfifo "$tmp/fifo"
expect_status 2 "ntk --critic FIFO" -- timeout 20 "$bin" ntk --critic "$tmp/fifo" --bag "$bag"
grep -q "fifo: not a regular file (a FIFO)" "$tmp/err" || fail "ntk --critic FIFO: $(cat "$tmp/err")"
expect_status 2 "ntk --bag FIFO" -- timeout 20 "$bin" ntk --critic "$tmp/preset.safetensors" --bag "$tmp/fifo"
expect_status 2 "pretrain --init FIFO" -- timeout 20 "$bin" pretrain --bag "$bag" --init "$tmp/fifo" --out "$tmp/x.safetensors"
expect_status 2 "train --critic-init FIFO" -- timeout 20 "$bin" train --task cartpole_swingup --steps 10 --critic-init "$tmp/fifo" --out "$tmp/fifo_run"
expect_status 0 "collect cartpole_balance (the dimensions of cartpole_swingup)" -- "$bin" collect --task cartpole_balance --episodes 1 --action-repeat 8 --out "$tmp/balance.bag"
expect_status 2 "ntk: a cartpole_swingup critic on a cartpole_balance bag" -- "$bin" ntk --critic "$tmp/preset.safetensors" --bag "$tmp/balance.bag" --n 8
grep -q "critic of task cartpole_swingup (its metadata), the bag is of task cartpole_balance" "$tmp/err" ||
  fail "ntk of another task: $(cat "$tmp/err")"
expect_status 2 "render --out into a missing directory" -- "$bin" render --task cartpole_swingup --out "$tmp/missing/frame.png"

# ---- SIGINT -------------------------------------------------------------------------------------
# collect: Ctrl-C closes the bag (whole episodes) and exits 130.
slow=$tmp/interrupted.bag
"$bin" collect --task cartpole_swingup --episodes 100000 --out "$slow" >"$tmp/out" 2>"$tmp/err" &
pid=$!
wait_for "[ -s '$slow.active' ]" 30 || fail "collect never started writing"
sleep 0.5
kill -INT $pid
wait $pid
status=$?
[ $status -eq 130 ] && pass "collect: exit 130 after SIGINT" || fail "collect after SIGINT: exit $status $(cat "$tmp/err")"
if rosbag info "$slow" >"$tmp/info" 2>&1 && grep -q "ntk_sac/Transition" "$tmp/info"; then
  pass "collect after SIGINT: rosbag info reads the bag"
else fail "collect after SIGINT: rosbag info: $(cat "$tmp/info")"; fi

# train: Ctrl-C saves a checkpoint (130); the same command resumes and runs to the end.
run=$tmp/run
# An array, not a function: `$!` of a backgrounded function would be a subshell, not ntk_sac.
train=("$bin" train --task cartpole_swingup --steps 30000 --seed-steps 200 --hidden "32,32"
  --batch 32 --eval-every 15000 --eval-episodes 1 --threads 1 --out "$run")
"${train[@]}" >"$tmp/train1" 2>&1 &
pid=$!
wait_for "grep -q '^training' '$tmp/train1'" 30 || fail "train never started"
sleep 0.5
kill -INT $pid
wait $pid
status=$?
[ $status -eq 130 ] && pass "train: exit 130 after SIGINT" || fail "train after SIGINT: exit $status $(tail -3 "$tmp/train1")"
grep -q "run the same command to resume" "$tmp/train1" || fail "train: no resume hint"
"${train[@]}" >"$tmp/train2" 2>&1
status=$?
stopped=$(sed -n 's/^interrupted at step \([0-9]*\):.*/\1/p' "$tmp/train1")
resumed=$(sed -n 's/^resumed at step \([0-9]*\) .*/\1/p' "$tmp/train2")
if [ $status -eq 0 ] && [ -n "$stopped" ] && [ "$resumed" = "$stopped" ] && [ "$stopped" -lt 30000 ] &&
  grep -q "^done: 30000 steps" "$tmp/train2"; then
  pass "train: the same command resumed at step $resumed and finished"
else fail "train resume: exit $status: $(tail -5 "$tmp/train2")"; fi

# ---- resuming a damaged run directory -----------------------------------------------------------
# A cut train.csv row or an absurd step count in the checkpoint stops the resume, named (exit 2).
damaged=$tmp/damaged
short=("$bin" train --task cartpole_swingup --seed-steps 100 --hidden "16,16" --batch 16
  --eval-every 100000 --eval-episodes 1 --log-every 50 --threads 1 --out "$damaged")
"${short[@]}" --steps 300 >/dev/null 2>&1 || fail "train of the run to damage"
cp "$damaged/train.csv" "$tmp/train.csv.good"
head -c -3 "$tmp/train.csv.good" >"$damaged/train.csv"
expect_status 2 "train resuming after a cut train.csv row" -- "${short[@]}" --steps 400
grep -q "train.csv row [0-9]* .* is cut short" "$tmp/err" || fail "cut row: $(cat "$tmp/err")"
cp "$tmp/train.csv.good" "$damaged/train.csv"
/usr/bin/python3 - "$damaged/checkpoint.safetensors" <<'PY'
import json, struct, sys
path = sys.argv[1]
data = open(path, "rb").read()
n = struct.unpack("<Q", data[:8])[0]
header = json.loads(data[8:8 + n])
header["__metadata__"]["loop.step"] = "99999999999"
text = json.dumps(header).encode()
text += b" " * ((8 - len(text) % 8) % 8)
open(path, "wb").write(struct.pack("<Q", len(text)) + text + data[8 + n:])
PY
expect_status 2 "train resuming a checkpoint at step 99999999999" -- "${short[@]}" --steps 400
grep -q "loop.step = '99999999999' is not an integer in \[0, 300\]" "$tmp/err" ||
  fail "absurd step: $(cat "$tmp/err")"
if grep -q "^done" "$tmp/out"; then fail "absurd step: reported done"; fi

# ---- pixels: collect --pixels, a pixel critic pretrained and its NTK, bad pairings refused ---------
pbag=$tmp/pixels.bag
expect_status 0 "collect --pixels" -- "$bin" collect --task cartpole_swingup --episodes 1 --seed 2 \
  --pixels --out "$pbag"
grep -q "125 transitions of cartpole_swingup (1 episodes, seed 2, action repeat 8)" "$tmp/out" ||
  fail "collect --pixels: not PlaNet's action repeat 8 for cartpole: $(cat "$tmp/out")"
grep -q "126 frames 84x84 on /frame" "$tmp/out" || fail "collect --pixels: frames: $(cat "$tmp/out")"
info=$(PATH=/usr/bin:$PATH rosbag info "$pbag" 2>&1)
if grep -q "/frame .*126 msgs .*ntk_sac/Frame" <<<"$info" &&
  grep -q "/transition .*125 msgs" <<<"$info"; then pass "rosbag info reads the pixel bag"
else fail "rosbag info on the pixel bag: $info"; fi
ppre() { "$bin" pretrain --bag "$pbag" --hidden 16 --probe-n 4 --epochs 1 --batch 64 --json "$@"; }
# The preset's lr (Table A.1, 1e-6) blows a pixel critic's kernel up in one epoch: refused as
# diverged; 1e-10 is stable (docs/results/pixels.md).
expect_status 1 "pretrain a pixel critic at the preset's lr" -- ppre --out "$tmp/pixel_preset.safetensors"
grep -q "Q. diverged in epoch 1 (the NTK's mean diagonal on the probe grew" "$tmp/err" ||
  fail "pixel critic at lr 1e-6: not diverged: $(cat "$tmp/err")"
expect_status 0 "pretrain a pixel critic" -- ppre --lr 1e-10 --out "$tmp/pixel.safetensors"
json_check "$tmp/out" "j['status'] == 'done' and j['config']['mu'] == 1e-4 and j['config']['a'] == 1 and j['config']['b'] == 1 and j['steps'] == 2 and j['pairs'] == 124" \
  "pretrain on a pixel bag: mu 1e-4, a = b = 1, both heads stepping together"
expect_status 0 "ntk of the pixel critic" -- "$bin" ntk --critic "$tmp/pixel.safetensors" --bag "$pbag" --n 4 --json
json_check "$tmp/out" "j['n'] == 4 and j['mean_diagonal'] > 0" "ntk on a pixel critic and a pixel bag"
expect_status 2 "a state critic on a pixel bag" -- ppre --init "$tmp/preset.safetensors" --out "$tmp/x.safetensors"
grep -q "not a pixel critic (a state critic of obs_dim 5)" "$tmp/err" || fail "state critic on pixels: $(cat "$tmp/err")"
expect_status 2 "a pixel critic on a state bag" -- pretrain --no-preset --init "$tmp/pixel.safetensors" \
  --out "$tmp/y.safetensors"
grep -q "a pixel critic (encoder + MLP); it pretrains on a pixel bag" "$tmp/err" || fail "pixel critic on states: $(cat "$tmp/err")"
expect_status 2 "ntk: a pixel critic on a state bag" -- "$bin" ntk --critic "$tmp/pixel.safetensors" --bag "$bag" --n 4
grep -q "has no frames" "$tmp/err" || fail "ntk pixel critic on states: $(cat "$tmp/err")"

if [ $failures -gt 0 ]; then
  echo "$failures check(s) failed" >&2
  exit 1
fi
echo "all CLI checks passed"
