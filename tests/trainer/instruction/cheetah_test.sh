#!/bin/sh
# Instruction network on rendered cheetah videos (side camera, 64 x 64), held-out-video accuracy
# and ROC AUC:
#   run-vs-random:  Do = scripted forward gait (dodont-render --controller run-forward),
#                   Don't = uniform random actions;
#   right-vs-left:  Do = running forward (+x, right in the side view), Don't = running backward.
# usage: cheetah_test.sh DODONT_TRAIN DODONT_RENDER TASK SEED [EPOCHS [MIN_ACC]]
# Prints the last epoch's metrics; with MIN_ACC (a learning test) fails below it.
train="$1"
render="$2"
task="$3"
seed="${4:-1}"
epochs="${5:-8}"
min_acc="$6"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

case "$task" in
run-vs-random) do_args="--controller run-forward" dont_args="--random" ;;
right-vs-left) do_args="--controller run-forward" dont_args="--controller run-backward" ;;
*) echo "FAIL: unknown task '$task' (run-vs-random, right-vs-left)"; exit 1 ;;
esac
# 12 videos per class of 200 steps (201 frames); the episode seeds differ per class and per seed.
"$render" --env cheetah $do_args --episodes 12 --seed $((1000 * seed + 100)) --out "$tmp/do" \
  2>/dev/null &&
  "$render" --env cheetah $dont_args --episodes 12 --seed $((1000 * seed + 500)) \
    --out "$tmp/dont" 2>/dev/null || { echo "FAIL: dodont-render"; exit 1; }

# Budget: 4 of 12 videos per class held out; EPOCHS epochs of 8192 pairs at batch 256 (32 Adam
# steps each) at the paper's lr 1e-4.
start=$(date +%s)
"$train" instruction --do "$tmp/do" --dont "$tmp/dont" --val-fraction 0.34 --seed "$seed" \
  --batch 256 --epochs "$epochs" --epoch-pairs 8192 --lr 1e-4 --threads 1 \
  --metrics "$tmp/metrics.jsonl" --out "$tmp/instruction.ddnt" 2>"$tmp/log" ||
  { echo "FAIL: training"; cat "$tmp/log"; exit 1; }
end=$(date +%s)
last=$(tail -n 1 "$tmp/metrics.jsonl")
echo "cheetah $task seed $seed, $epochs epochs, $((end - start)) s: $last"
acc=$(echo "$last" | sed -n 's/.*"val_accuracy": \([-0-9.]*\).*/\1/p')
auc=$(echo "$last" | sed -n 's/.*"val_auc": \([-0-9.]*\).*/\1/p')
[ -n "$acc" ] && [ -n "$auc" ] || { echo "FAIL: no val_accuracy / val_auc in the metrics"; exit 1; }
[ -z "$min_acc" ] && exit 0
if awk -v a="$acc" -v m="$min_acc" 'BEGIN { exit !(a >= m) }'; then
  echo "PASS: held-out accuracy $acc (need $min_acc), AUC $auc"
else
  echo "FAIL: held-out accuracy $acc (need $min_acc), AUC $auc"
  exit 1
fi
