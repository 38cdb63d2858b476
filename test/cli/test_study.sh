#!/usr/bin/env bash
# ctest `study`: a small study (test/study/small_study.yaml) end to end through the built tool.
# `study run --jobs 2` interrupted by SIGINT, then killed, and run again finishes; `study plan |
# parallel -j2` into a second directory gives byte-identical curves (so resume and the external
# engine both make the same runs); paired runs start from one critic; `study report` writes tables that
# parse and plots that are not blank; bad study files and a foreign directory are refused; a
# damaged train.csv is named; the study's archive redraws its report and resumes with nothing to run.
# Usage: test/cli/test_study.sh path/to/ntk_sac REPOSITORY
set -uo pipefail
bin=${1:?usage: test_study.sh path/to/ntk_sac REPOSITORY}
repo=${2:?usage: test_study.sh path/to/ntk_sac REPOSITORY}
study=$repo/test/study/small_study.yaml
# shellcheck source-path=SCRIPTDIR source=checks.sh
source "$repo/test/cli/checks.sh"
checks_begin study_test

# 1. study run, interrupted once it is training, as Ctrl-C does (SIGINT to the whole process
# group), then resumed.
setsid "$bin" study run "$study" --dir "$tmp/a" --jobs 2 --progress-seconds 1 >"$tmp/run1.log" 2>&1 &
pid=$!
for _ in $(seq 1 400); do
  rows=$(cat "$tmp"/a/cartpole_balance/*/seed*/train/train.csv 2>/dev/null | wc -l)
  [ "$rows" -ge 6 ] && break
  sleep 0.02
done
kill -INT -- -"$(ps -o pgid= $pid | tr -d ' ')"
wait $pid
status=$?
if [ $status -eq 130 ]; then pass "study run interrupted (exit 130)"; else
  fail "interrupted study run: exit $status, expected 130"; cat "$tmp/run1.log" >&2; fi
# 1b. Then SIGKILL (a machine going down) once the runs are past their SIGINT checkpoints: each
# resumed run drops its rows past its checkpoint and redoes them (section 2 checks the curves).
last_steps() { for f in "$tmp"/a/cartpole_balance/*/seed*/train/train.csv; do tail -1 "$f"; done |
  awk -F, '$1 ~ /^[0-9]+$/ { s += $1 } END { print s + 0 }'; }
at_sigint=$(last_steps)
setsid "$bin" study run "$study" --dir "$tmp/a" --jobs 2 >"$tmp/run1b.log" 2>&1 &
pid=$!
for _ in $(seq 1 400); do
  [ "$(last_steps)" -ge $((at_sigint + 750)) ] && break
  sleep 0.02
done
pgid=$(ps -o pgid= $pid | tr -d ' ')
[ -n "$pgid" ] && kill -KILL -- -"$pgid"
wait $pid 2>/dev/null
unfinished=$((4 - $(ls "$tmp"/a/cartpole_balance/*/seed*/done 2>/dev/null | wc -l)))
[ -n "$pgid" ] && [ $unfinished -gt 0 ] && pass "study run killed with $unfinished runs unfinished" ||
  fail "the study ended before its SIGKILL"
# 1c. Ctrl-C while trains are under way, on a longer copy of the study (the small one's trains can
# end between two looks): each train gets the SIGINT once and saves its checkpoint.
sed 's/^steps: 2500/steps: 20000/' "$study" >"$tmp/long.yaml"
setsid "$bin" study run "$tmp/long.yaml" --dir "$tmp/long" --jobs 2 >"$tmp/long.log" 2>&1 &
pid=$!
for _ in $(seq 1 1000); do
  training=0
  for d in "$tmp"/long/cartpole_balance/*/seed*; do
    [ -e "$d/done" ] || [ "$(cat "$d/train/train.csv" 2>/dev/null | wc -l)" -lt 3 ] ||
      training=$((training + 1))
  done
  [ $training -gt 0 ] && break
  sleep 0.02
done
kill -INT -- -"$(ps -o pgid= $pid | tr -d ' ')"
wait $pid
saved=0 lost=0
for log in "$tmp"/long/cartpole_balance/*/seed*/log.txt; do
  [ -e "${log%log.txt}done" ] || ! grep -q "^\$ .* train " "$log" && continue
  if tail -n 1 "$log" | grep -q "^interrupted at step .*: checkpoint saved"; then saved=$((saved + 1))
  else lost=$((lost + 1)); fi
done
if [ $saved -gt 0 ] && [ $lost -eq 0 ] && [ -z "$(find "$tmp/long" -name '*.tmp.*')" ]; then
  pass "Ctrl-C: each of the $saved trains under way saved its checkpoint"; else
  fail "Ctrl-C: $saved trains saved a checkpoint, $lost did not"; tail -n 2 "$tmp"/long/cartpole_balance/*/seed*/log.txt >&2; fi
rm -rf "$tmp/long"
if "$bin" study run "$study" --dir "$tmp/a" --jobs 2 >"$tmp/run2.log" 2>&1; then
  pass "study run resumed to the end"; else fail "resumed study run"; cat "$tmp/run2.log" >&2; fi
grep -q "ETA" "$tmp/run2.log" && pass "progress lines with ETA" || fail "no progress/ETA line"
done_runs=$(ls "$tmp"/a/cartpole_balance/*/seed*/done 2>/dev/null | wc -l)
[ "$done_runs" -eq 4 ] && pass "4 runs done" || fail "$done_runs runs done, expected 4"

# 2. The same study through GNU parallel: the same runs, byte for byte.
if "$bin" study plan "$study" --dir "$tmp/b" >"$tmp/plan.txt" && [ "$(wc -l <"$tmp/plan.txt")" -eq 4 ]; then
  pass "study plan: one command per run"; else fail "study plan"; fi
if parallel --will-cite -j2 <"$tmp/plan.txt" >"$tmp/parallel.log" 2>&1; then pass "plan | parallel -j2"; else
  fail "plan | parallel -j2"; cat "$tmp/parallel.log" >&2; fi
same=0
for f in "$tmp"/a/cartpole_balance/*/seed*/train/{eval,train}.csv; do
  g=${f/$tmp\/a/$tmp\/b}
  cmp -s "$f" "$g" && same=$((same + 1)) || fail "$f and $g differ"
done
[ $same -eq 8 ] && pass "resumed study run and parallel give identical eval.csv and train.csv"

# 3. Paired: the pretraining of seed S starts from the critic the random-init run of seed S had.
if /usr/bin/python3 - "$tmp/a/cartpole_balance" <<'PY'
import json, struct, sys
def tensors(path):
    data = open(path, "rb").read()
    n = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + n])
    body = data[8 + n:]
    return {k: body[v["data_offsets"][0]:v["data_offsets"][1]]
            for k, v in header.items() if k != "__metadata__"}
root = sys.argv[1]
for seed in (1, 2):
    a = tensors(f"{root}/random_init/seed{seed}/train/critic_init.safetensors")
    b = tensors(f"{root}/pretrained/seed{seed}/critic_start.safetensors")
    assert a == b, f"seed {seed}: the initial critics differ"
    c = tensors(f"{root}/pretrained/seed{seed}/train/critic_init.safetensors")
    assert c != a, f"seed {seed}: the pretrained run did not start from its pretrained critic"
a1 = tensors(f"{root}/random_init/seed1/train/critic_init.safetensors")
a2 = tensors(f"{root}/random_init/seed2/train/critic_init.safetensors")
assert a1 != a2, "seeds 1 and 2 share an initial critic"
PY
then pass "paired initial critics"; else fail "paired initial critics"; fi

# 4. The report: tables that parse, plots that are not blank (learning curves, NTK during training).
if "$bin" study report "$tmp/a" >"$tmp/report.log" 2>&1; then pass "study report"; else
  fail "study report"; cat "$tmp/report.log" >&2; fi
if /usr/bin/python3 - "$tmp/a/report" <<'PY'
import csv, sys
import matplotlib.image as mpimg
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/summary.csv")))
assert [r["condition"] for r in rows] == ["random_init", "pretrained"], rows
for r in rows:
    assert int(r["seeds"]) == 2 and float(r["final_low"]) <= float(r["final"]) <= float(r["final_high"]), r
    # Wall time: the mean over seeds of the last wall_s of each run's episodes.csv, in hours.
    walls = [float(list(csv.DictReader(open(f"{out}/../cartpole_balance/{r['condition']}/seed{s}/train/episodes.csv")))[-1]["wall_s"])
             for s in (1, 2)]
    assert abs(float(r["wall_hours"]) - sum(walls) / 2 / 3600) <= 1e-5 * float(r["wall_hours"]), (r, walls)
assert rows[1]["final_diff"] != "" and rows[1]["ntk_ratio_before"] != "nan", rows[1]
curves = list(csv.DictReader(open(f"{out}/curves.csv")))
assert len(curves) == 2 * 3, len(curves)  # evaluations at 1000, 2000 and 2500 per condition
ntk = list(csv.DictReader(open(f"{out}/ntk_curves.csv")))
# Rows at updates 0, 500, ..., 2000 (the last: the final critic), two metrics, two conditions.
assert len(ntk) == 2 * 2 * 5, len(ntk)
assert {r["metric"] for r in ntk} == {"ratio", "td_interference_ratio"}, ntk[0]
for r in ntk:
    assert int(r["seeds"]) == 2 and float(r["low"]) <= float(r["mean"]) <= float(r["high"]), r
assert [int(r["step"]) for r in ntk if r["condition"] == "pretrained" and r["metric"] == "ratio"] \
    == [500, 1000, 1500, 2000, 2500]
for name in ("cartpole_balance.png", "curves_grid.png", "cartpole_balance_ntk.png"):
    image = mpimg.imread(f"{out}/{name}")
    assert image.shape[0] > 200 and image.shape[1] > 300, image.shape
    assert image[..., :3].std() > 0.05, f"{name} looks blank"
assert "| pretrained | 2 |" in open(f"{out}/summary.md").read()
pairs = list(csv.DictReader(open(f"{out}/pairs.csv")))
assert [(p["condition"], p["reference"], p["seeds"]) for p in pairs] == [("pretrained", "random_init", "2")], pairs
for key in ("final_diff", "final_diff_low", "final_diff_high", "auc_diff", "auc_diff_low", "auc_diff_high"):
    assert pairs[0][key] == rows[1][key], (key, pairs[0], rows[1])
assert "| pretrained - random_init | 2 |" in open(f"{out}/summary.md").read()
PY
then pass "report tables parse, plots not blank"; else fail "report contents"; fi

# 4a. A run under way (no `done`, one evaluation so far): left out of the report, included by
# --partial, which cuts its condition to the seeds' common evaluations.
cp -r "$tmp/a" "$tmp/partial"
under_way=$tmp/partial/cartpole_balance/pretrained/seed2
rm "$under_way/done"
head -2 "$under_way/train/eval.csv" >"$tmp/eval1" && mv "$tmp/eval1" "$under_way/train/eval.csv"
if "$bin" study report "$tmp/partial" >"$tmp/partial1.log" 2>&1 &&
  grep -q "1 runs not finished yet, left out" "$tmp/partial1.log" &&
  grep -q "^cartpole_balance,pretrained,1,2500," "$tmp/partial/report/summary.csv" &&
  "$bin" study report --partial "$tmp/partial" >"$tmp/partial2.log" 2>&1 &&
  grep -q "1 runs under way, included" "$tmp/partial2.log" &&
  grep -q "^cartpole_balance,pretrained,2,1000," "$tmp/partial/report/summary.csv" &&
  grep -q "^cartpole_balance,random_init,2,2500," "$tmp/partial/report/summary.csv" &&
  grep -q "^\*\*Partial\*\*" "$tmp/partial/report/summary.md"; then
  pass "a run under way: left out, or with --partial included to its last evaluation"; else
  fail "report --partial"; cat "$tmp/partial1.log" "$tmp/partial2.log" "$tmp/partial/report/summary.csv" >&2; fi

# 4a'. A run that has begun but not yet evaluated (eval.csv a header, ntk.csv its first rows) is
# left out whole: its NTK rows must not be averaged with the other seeds' curves.
cp -r "$tmp/a" "$tmp/begun"
begun=$tmp/begun/cartpole_balance/random_init/seed2
rm "$begun/done"
head -1 "$begun/train/eval.csv" >"$tmp/eval0" && mv "$tmp/eval0" "$begun/train/eval.csv"
if "$bin" study report --partial "$tmp/begun" >"$tmp/begun.log" 2>&1 &&
  grep -q "1 runs without an evaluation yet, left out" "$tmp/begun.log" &&
  ! grep -q "under way, included" "$tmp/begun.log" &&
  grep -q "^cartpole_balance,random_init,1,2500," "$tmp/begun/report/summary.csv" &&
  [ -z "$(awk -F, '$2 == "random_init" && $8 != 1' "$tmp/begun/report/ntk_curves.csv" | grep -v '^task,')" ] &&
  grep -q "^cartpole_balance,random_init," "$tmp/begun/report/ntk_curves.csv"; then
  pass "a run not yet evaluated: left out of the curves and of the NTK curves"; else
  fail "report --partial of a run not yet evaluated"
  cat "$tmp/begun.log" "$tmp/begun/report/summary.csv" "$tmp/begun/report/ntk_curves.csv" >&2; fi

# 4b. The archive of the study (scripts/archive_study.sh: no checkpoints or bags) redraws the
# same tables, and a study run on a copy of it finds every run finished.
if "$repo/scripts/archive_study.sh" "$tmp/a" "$tmp/archive" >"$tmp/archive.log" 2>&1 &&
  [ -z "$(find "$tmp/archive" -name '*.bag' -o -name 'checkpoint*' -o -name 'critic*')" ] &&
  "$bin" study report "$tmp/archive" >"$tmp/report2.log" 2>&1 &&
  cmp -s "$tmp/a/report/summary.csv" "$tmp/archive/report/summary.csv"; then
  pass "the archived study redraws the same summary.csv"; else
  fail "archive_study.sh / report of the archive"; cat "$tmp/archive.log" "$tmp/report2.log" >&2; fi
cp -r "$tmp/archive" "$tmp/resumed"
if "$bin" study run "$study" --dir "$tmp/resumed" --jobs 2 >"$tmp/resumed.log" 2>&1 &&
  grep -q "study done: 4 runs, 0 failed" "$tmp/resumed.log" &&
  [ -z "$(find "$tmp/resumed" -name 'checkpoint*')" ]; then
  pass "a study run on the archive has nothing left to run"; else
  fail "study run on the archive"; cat "$tmp/resumed.log" >&2; fi

# 5. Bad input, before any run starts.
printf 'tasks: [cartpole_balance]\nseeds: [1]\nsteps: 100\nconditions:\n  a: {batch_sise: 3}\n' >"$tmp/bad.yaml"
"$bin" study run "$tmp/bad.yaml" --dir "$tmp/c" >"$tmp/out" 2>&1
status=$?
if [ $status -eq 2 ] && grep -q "line 5: unknown setting 'batch_sise'" "$tmp/out" && [ ! -e "$tmp/c" ]; then
  pass "unknown setting named with its line, nothing started"; else fail "bad study file: exit $status"; cat "$tmp/out" >&2; fi
sed 's/steps: 2500/steps: 3000/' "$study" >"$tmp/other.yaml"
"$bin" study run "$tmp/other.yaml" --dir "$tmp/a" >"$tmp/out" 2>&1
status=$?
if [ $status -eq 2 ] && grep -q "holds runs of another study" "$tmp/out"; then
  pass "a directory of another study refused"; else fail "foreign directory: exit $status"; cat "$tmp/out" >&2; fi

# 6. A damaged train.csv of an unfinished run is named when the progress is counted.
damaged=$tmp/a/cartpole_balance/random_init/seed1
rm "$damaged/done"
echo "99999999999999999999,1,2" >>"$damaged/train/train.csv"
"$bin" study run "$study" --dir "$tmp/a" >"$tmp/out" 2>&1
status=$?
if [ $status -eq 1 ] && grep -q "seed1/train/train.csv: the last row ('99999999999999999999,1,2') does not start with a step count" "$tmp/out"; then
  pass "a damaged train.csv is named"; else fail "damaged train.csv: exit $status"; cat "$tmp/out" >&2; fi

checks_end
