#!/usr/bin/env bash
# The main job, through the `ntk_sac` tool (no ROS master): on one task,
#   1. collect random-policy experience into a rosbag,
#   2. initialise a double critic and pretrain it with Algorithm 1 (task preset of Table A.1),
#   3. write the NTK heatmaps and metrics of both critics,
#   4. train SAC from the pretrained critic and from the same critic before pretraining,
#   5. print both learning curves side by side.
# The ROS version of the same pipeline is launch/experiment.launch (docs/ros.md).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ws=${NTK_SAC_WS:-$repo/build/ws}
tool=${NTK_SAC_TOOL:-$ws/devel/lib/ntk_sac/ntk_sac}

# Table A.1's lambda (1e-6) diverges within a few steps on these critics (docs/pretraining.md).
# The default is the measured setting that visibly conditions the kernel and stays finite: a Tanh
# critic, 20 episodes, 100 epochs at lr 1e-8 (ratio 0.81 -> 0.14 on a random probe; ReLU critics
# diverge at this lr, and at lr 3e-9 neither moves the ratio: docs/results/main_job.md).
task=cartpole_swingup seed=1 episodes=20 hidden=256,256 activation=tanh epochs=100 lr=1e-8
steps=15000 eval_every=2500 eval_episodes=5 out=""
usage() {
  cat <<USAGE
Usage: scripts/experiment.sh [--task T] [--seed S] [--episodes N] [--hidden W,W]
                             [--activation relu|tanh] [--epochs E] [--lr L] [--steps N]
                             [--eval-every K] [--eval-episodes E] [--out DIR]
Small defaults: task $task, $episodes random episodes, $activation critic $hidden, $epochs
pretraining epochs at lr $lr,
$steps SAC steps per run, eval every $eval_every steps over $eval_episodes episodes.
The paper's scale: --episodes 100 --epochs 100 --hidden 1024,1024 --steps 1000000.
Output: DIR (default runs/<task>_<time>) with experience.bag, critic_init.safetensors,
critic_pretrained.safetensors, ntk_*.png/json, sac_pretrained/ and sac_random/ (eval.csv, ...).
USAGE
}
while [ $# -gt 0 ]; do
  case "$1" in
    --task) task=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --episodes) episodes=$2; shift 2 ;;
    --hidden) hidden=$2; shift 2 ;;
    --activation) activation=$2; shift 2 ;;
    --epochs) epochs=$2; shift 2 ;;
    --lr) lr=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --eval-every) eval_every=$2; shift 2 ;;
    --eval-episodes) eval_episodes=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "experiment.sh: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[ -x "$tool" ] || { echo "experiment.sh: $tool not built (run scripts/build.sh)" >&2; exit 1; }
out=${out:-$repo/runs/${task}_$(date +%Y%m%d_%H%M%S)}
mkdir -p "$out"
echo "== experiment: $task, seed $seed -> $out"

echo "== 1/5 collect: $episodes random episodes"
"$tool" collect --task "$task" --episodes "$episodes" --seed "$seed" --out "$out/experience.bag"

echo "== 2/5 pretrain: Algorithm 1, $epochs epochs, $activation critic $hidden"
"$tool" pretrain --bag "$out/experience.bag" --task "$task" --hidden "$hidden" --seed "$seed" \
  --activation "$activation" --epochs 0 --out "$out/critic_init.safetensors" >/dev/null
"$tool" pretrain --bag "$out/experience.bag" --task "$task" --init "$out/critic_init.safetensors" \
  --seed "$seed" --epochs "$epochs" --lr "$lr" --out "$out/critic_pretrained.safetensors" \
  --json >"$out/pretrain.json"

echo "== 3/5 NTK of 64 random pairs, before and after pretraining"
"$tool" ntk --critic "$out/critic_init.safetensors" --critic "$out/critic_pretrained.safetensors" \
  --bag "$out/experience.bag" --n 64 --shuffle "$seed" --png "$out/ntk_before_after.png" --json \
  | tee "$out/ntk.json"

for init in pretrained init; do
  name=$([ "$init" = init ] && echo random || echo pretrained)
  echo "== $([ "$name" = pretrained ] && echo 4 || echo 5)/5 SAC from the $name critic: $steps steps"
  "$tool" train --task "$task" --steps "$steps" --seed "$seed" --out "$out/sac_$name" \
    --critic-init "$out/critic_$init.safetensors" --hidden "$hidden" --activation "$activation" \
    --batch 256 \
    --eval-every "$eval_every" --eval-episodes "$eval_episodes"
done

echo "== learning curves (mean eval return)"
"$(dirname "$0")/print_curves.sh" "$out"
/usr/bin/python3 "$(dirname "$0")/plot_runs.py" "$out"
echo "== one seed proves nothing: these two curves are one draw each. To see whether pretraining"
echo "   helps, and by how much, compare over seeds with confidence intervals (docs/studies.md):"
echo "   ntk_sac study run docs/results/study/fig2_cartpole_swingup/study.yaml --dir runs/fig2 --jobs 2"
echo "== done: $out"
