#!/usr/bin/env bash
# ctest `load_pytorch_sac`: the whole-agent checkpoint of a tiny `ntk_sac train` run has
# pytorch_sac's shapes (log_alpha 0-d) and names itself a whole agent; then, when PyTorch is
# installed, scripts/load_pytorch_sac.py loads it into pytorch_sac's SACAgent and resumes a few
# updates, also from a checkpoint of the older layout (log_alpha [1]), and refuses a critic file.
# Skipped (exit 77) after the first checks when PyTorch (python3-torch) is not installed.
# Usage: test_load_pytorch_sac.sh path/to/ntk_sac REPOSITORY
set -euo pipefail
bin=$1
repo=$2
tmp=$(mktemp -d /tmp/ntk_sac_load_pytorch_sac.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
"$bin" train --task cartpole_swingup --steps 1100 --num-seed-steps 1000 --hidden 16,16 \
  --batch 16 --eval-episodes 0 --seed 1 --out "$tmp/run" >"$tmp/train.log" 2>&1 ||
  { tail -n 20 "$tmp/train.log"; exit 1; }
ckpt=$tmp/run/checkpoint.safetensors
/usr/bin/python3 - "$ckpt" "$tmp/old.safetensors" <<'PY'
import json, struct, sys
raw = open(sys.argv[1], "rb").read()
(n,) = struct.unpack("<Q", raw[:8])
header = json.loads(raw[8:8 + n])
shape, fmt = header["log_alpha"]["shape"], header["__metadata__"]["format"]
print("log_alpha shape", shape, "format", fmt)
if shape != [] or fmt != "ntk_sac.sac_agent":
    sys.exit("FAIL: expected log_alpha of shape [] and format ntk_sac.sac_agent")
# The same checkpoint in the older layout: log_alpha of shape [1] (same bytes).
header["log_alpha"]["shape"] = [1]
text = json.dumps(header).encode()
text += b" " * (-len(text) % 8)
open(sys.argv[2], "wb").write(struct.pack("<Q", len(text)) + text + raw[8 + n:])
PY
if ! /usr/bin/python3 -c 'import torch' 2>/dev/null; then
  echo "SKIPPED: PyTorch is not installed (scripts/install_deps.sh --bench installs python3-torch)"
  exit 77
fi
load=$repo/scripts/load_pytorch_sac.py
/usr/bin/python3 "$load" "$ckpt" --updates 5 | tee "$tmp/out"
grep -q "^resumed 5 updates" "$tmp/out" || { echo "FAIL: no resumed updates"; exit 1; }
/usr/bin/python3 "$load" "$tmp/old.safetensors" --updates 2 | tee "$tmp/old_out"
grep -q "note: log_alpha of shape \[1\]" "$tmp/old_out" || { echo "FAIL: old layout not noted"; exit 1; }
status=0
/usr/bin/python3 "$load" "$tmp/run/critic.safetensors" 2>"$tmp/err" || status=$?
cat "$tmp/err"
[ $status -eq 2 ] && grep -q "not a whole agent (format ntk_sac.double_q_critic)" "$tmp/err" ||
  { echo "FAIL: a critic file was not refused (exit $status)"; exit 1; }
echo "load_pytorch_sac: the whole agent loads into pytorch_sac's SACAgent and resumes training"
