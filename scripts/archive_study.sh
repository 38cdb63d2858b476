#!/usr/bin/env bash
# Copies a study directory's results into DEST without the large files (checkpoints, critics,
# experience bags, NTK probes over 1 MB), laid out as a study directory itself, so that what is
# committed under docs/results/study/ both redraws its report and continues the study on another
# machine:
#   ntk_sac study report DEST                      # the report from the archived runs
#   cp -r DEST runs/s && ntk_sac study run runs/s/study.yaml --dir runs/s --jobs 2
#                                                  # finished runs kept, the others run
# Only finished runs (a `done` file) are archived: an unfinished one needs its checkpoint to
# resume, so it is left out and runs again from its start. Files of runs no longer in STUDY_DIR
# are kept in DEST (archiving is additive).
# Usage: scripts/archive_study.sh STUDY_DIR DEST
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: scripts/archive_study.sh STUDY_DIR DEST" >&2; exit 2; }
src=$1 dest=$2
[ -f "$src/study.yaml" ] || { echo "archive_study.sh: $src holds no study.yaml (not a study directory)" >&2; exit 1; }
if [ -f "$dest/study.yaml" ] && ! cmp -s "$src/study.yaml" "$dest/study.yaml"; then
  echo "archive_study.sh: $dest holds another study (its study.yaml differs from $src's)" >&2
  exit 1
fi
mkdir -p "$dest"
cp "$src/study.yaml" "$dest/"
[ -d "$src/report" ] && { rm -rf "$dest/report"; cp -r "$src/report" "$dest/"; }
runs=0 max_probe_bytes=$((1024 * 1024))
while IFS= read -r done_file; do
  run=$(dirname "$done_file")
  rel=${run#"$src"/}
  mkdir -p "$dest/$rel/train"
  for f in run.yaml "done" log.txt pretrain.json; do
    [ -f "$run/$f" ] && cp "$run/$f" "$dest/$rel/"
  done
  for f in config.yaml train.csv eval.csv episodes.csv ntk.csv; do
    [ -f "$run/train/$f" ] && cp "$run/train/$f" "$dest/$rel/train/"
  done
  # A state run's probe is kilobytes; a pixel run's holds its frame stacks (about 49 MB).
  probe=$run/train/ntk_probe.safetensors
  [ -f "$probe" ] && [ "$(stat -c %s "$probe")" -le "$max_probe_bytes" ] && cp "$probe" "$dest/$rel/train/"
  runs=$((runs + 1))
done < <(find "$src" -mindepth 2 -name "done" -type f | sort)
echo "archive_study.sh: $runs finished runs of $src in $dest ($(du -sh "$dest" | cut -f1))"
