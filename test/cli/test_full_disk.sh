#!/usr/bin/env bash
# ctest `full_disk`: on a full disk (a 3 MiB tmpfs) collect, pretrain, ntk and train say so and
# exit 1, leaving the files they had written before as they were and no temporary; the train run
# then resumes once there is room again. Needs root (mount): skipped (status 77) otherwise.
# Usage: test/cli/test_full_disk.sh path/to/ntk_sac
set -uo pipefail
bin=${1:?usage: test_full_disk.sh path/to/ntk_sac}
if [ "$(id -u)" != 0 ]; then echo "SKIP: needs root to mount a small tmpfs"; exit 77; fi
tmp=$(mktemp -d /tmp/ntk_sac_full_disk.XXXXXX)
disk=$tmp/disk
mkdir "$disk"
if ! mount -t tmpfs -o size=3m tmpfs "$disk"; then
  rm -rf "$tmp"
  echo "SKIP: cannot mount a tmpfs"
  exit 77
fi
trap 'umount "$disk"; rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }

# fill KIB: leaves about KIB KiB free on the disk.
fill() {
  rm -f "$disk/filler"
  local avail
  avail=$(df -k --output=avail "$disk" | tail -1)
  [ "$avail" -le "$1" ] || head -c $(((avail - $1) * 1024)) /dev/zero >"$disk/filler" 2>/dev/null
}
# expect_failure WHAT -- COMMAND...: exit 1 with a message naming the full disk, no core dump.
expect_failure() {
  local what=$1
  shift 2
  "$@" >"$tmp/out" 2>"$tmp/err"
  local got=$?
  if [ $got -eq 1 ] && grep -qi "no space left\|disk full\|cannot write\|cannot finish" "$tmp/err"; then
    pass "$what: exit 1, $(grep -i -m1 "no space\|disk full\|cannot" "$tmp/err" | cut -c1-150)"
  else
    fail "$what: exit $got, expected 1 with a message"
    tail -5 "$tmp/err" | sed 's/^/  stderr: /' >&2
  fi
}
# unchanged FILE DESCRIPTION: FILE still has the checksum recorded in FILE.sum.
unchanged() {
  if [ -f "$1" ] && [ "$(sha256sum <"$1")" = "$(cat "$1.sum")" ]; then pass "$2"; else fail "$2"; fi
}
remember() { for f in "$@"; do sha256sum <"$f" >"$f.sum"; done; }
no_temporaries() {
  local left
  left=$(find "$1" -name '*.tmp.*' -o -name '*.next' -o -name '.write_test' | head -3)
  if [ -z "$left" ]; then pass "$2: no temporary left"; else fail "$2: left $left"; fi
}

# Inputs off the small disk.
"$bin" collect --task cartpole_swingup --episodes 2 --seed 1 --out "$tmp/experience.bag" >/dev/null 2>&1 ||
  fail "collect of the inputs"
"$bin" pretrain --bag "$tmp/experience.bag" --hidden 32,32 --epochs 1 --probe-n 8 \
  --out "$tmp/critic.safetensors" >/dev/null 2>&1 || fail "pretrain of the inputs"

# ---- collect: a bag that does not fit -----------------------------------------------------------
echo "previous bag" >"$disk/experience.bag"
remember "$disk/experience.bag"
fill 100
expect_failure "collect" -- "$bin" collect --task cartpole_swingup --episodes 30 --out "$disk/experience.bag"
unchanged "$disk/experience.bag" "collect: the previous bag is as it was"
rm -f "$disk/experience.bag.active"

# ---- pretrain: a critic that does not fit -------------------------------------------------------
cp "$tmp/critic.safetensors" "$disk/critic.safetensors"
remember "$disk/critic.safetensors"
fill 100
expect_failure "pretrain" -- "$bin" pretrain --bag "$tmp/experience.bag" --hidden 256,256 --epochs 1 \
  --probe-n 8 --out "$disk/critic.safetensors"
unchanged "$disk/critic.safetensors" "pretrain: the previous critic is as it was"
no_temporaries "$disk" "pretrain"

# ---- ntk: a CSV and a heatmap that do not fit ---------------------------------------------------
echo "previous kernel" >"$disk/K.csv"
echo "previous heatmap" >"$disk/K.png"
remember "$disk/K.csv" "$disk/K.png"
fill 8
expect_failure "ntk --csv" -- "$bin" ntk --critic "$tmp/critic.safetensors" --bag "$tmp/experience.bag" \
  --n 128 --csv "$disk/K.csv"
unchanged "$disk/K.csv" "ntk --csv: the previous CSV is as it was"
fill 4
expect_failure "ntk --png" -- "$bin" ntk --critic "$tmp/critic.safetensors" --bag "$tmp/experience.bag" \
  --n 128 --png "$disk/K.png" --cell 8
unchanged "$disk/K.png" "ntk --png: the previous heatmap is as it was"
no_temporaries "$disk" "ntk"

# ---- train: a run directory whose next checkpoint does not fit ----------------------------------
rm -f "$disk/filler" "$disk"/*.sum "$disk"/K.* "$disk"/critic.safetensors "$disk"/experience.bag
run=$disk/run
train=("$bin" train --task cartpole_swingup --seed-steps 200 --hidden "64,64" --batch 32
  --eval-every 1000 --eval-episodes 1 --threads 1 --checkpoint-every 1000 --out "$run")
"${train[@]}" --steps 1000 >"$tmp/out" 2>&1 || fail "train: the first 1000 steps: $(tail -3 "$tmp/out")"
remember "$run/checkpoint.safetensors" "$run/critic.safetensors" "$run/actor.safetensors"
fill 40
expect_failure "train" -- "${train[@]}" --steps 3000
unchanged "$run/checkpoint.safetensors" "train: the previous checkpoint is as it was"
unchanged "$run/critic.safetensors" "train: the previous critic is as it was"
unchanged "$run/actor.safetensors" "train: the previous actor is as it was"
no_temporaries "$run" "train"
rm -f "$disk/filler"
if "${train[@]}" --steps 3000 >"$tmp/out" 2>&1 && grep -q "^resumed at step 1000 " "$tmp/out" &&
  grep -q "^done: 3000 steps" "$tmp/out"; then
  pass "train: with room again, the same command resumes at step 1000 and finishes"
else fail "train after the full disk: $(tail -3 "$tmp/out")"; fi

if [ $failures -gt 0 ]; then
  echo "$failures check(s) failed" >&2
  exit 1
fi
echo "all full-disk checks passed"
