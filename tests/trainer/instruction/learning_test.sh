#!/bin/sh
# Opt-in learning test: the instruction network, trained by `dodont-train instruction` on rendered
# point-mass videos (Do = move right, Don't = move left), tells held-out videos apart.
# usage: learning_test.sh DODONT_TRAIN DODONT_RENDER [SEED]
# Passes when the last epoch's held-out-video accuracy is >= 0.90 and AUC >= 0.95.
train="$1"
render="$2"
seed="${3:-1}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# 6 videos per class, 200 steps each (201 frames); the episode seeds differ between the classes.
"$render" --env point_mass --controller move-right --episodes 6 --seed 100 --out "$tmp/do" \
  2>/dev/null &&
  "$render" --env point_mass --controller move-left --episodes 6 --seed 200 --out "$tmp/dont" \
    2>/dev/null || { echo "FAIL: dodont-render"; exit 1; }

# Budget: 2 of 6 videos per class held out; 4 epochs of 8192 pairs at batch 256 (128 steps),
# Adam at the paper's 1e-4.
start=$(date +%s)
"$train" instruction --do "$tmp/do" --dont "$tmp/dont" --val-fraction 0.34 --seed "$seed" \
  --batch 256 --epochs 4 --epoch-pairs 8192 --lr 1e-4 --threads 2 \
  --metrics "$tmp/metrics.jsonl" --out "$tmp/instruction.ddnt" || { echo "FAIL: training"; exit 1; }
end=$(date +%s)
last=$(tail -n 1 "$tmp/metrics.jsonl")
echo "seed $seed, $((end - start)) s: $last"
acc=$(echo "$last" | sed -n 's/.*"val_accuracy": \([-0-9.]*\).*/\1/p')
auc=$(echo "$last" | sed -n 's/.*"val_auc": \([-0-9.]*\).*/\1/p')
[ -n "$acc" ] && [ -n "$auc" ] || { echo "FAIL: no val_accuracy / val_auc in the metrics"; exit 1; }
if awk -v a="$acc" -v u="$auc" 'BEGIN { exit !(a >= 0.90 && u >= 0.95) }'; then
  echo "PASS: held-out accuracy $acc, AUC $auc"
else
  echo "FAIL: held-out accuracy $acc (need 0.90), AUC $auc (need 0.95)"
  exit 1
fi
