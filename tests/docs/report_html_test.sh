#!/usr/bin/env bash
# report.html opens in a browser from its folder, with no server: tools/scripts/report.py on a
# demo-shaped folder made by the real tools (H.264 videos from dodont-render, an evaluation with its
# paths.png), rendered in headless Chromium, where every <img> must decode and every <video> must
# load its first frame. Then the same page with one image deleted must fail the check, and a folder
# without any stage's files must give one error line and exit 1.
#   report_html_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src=$1
bin=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
out=$work/demo
mkdir -p "$out"
fail() { echo "report_html_test: $*" >&2; exit 1; }
command -v chromium >/dev/null || fail "chromium is not installed (tools/scripts/bootstrap.sh installs it)"

# A demo-shaped folder, small: two Do/Don't videos, an evaluation, two skill videos.
for v in do_run dont_flip metra_run dodont_run; do
  "$bin/dodont-render" --env cheetah --random --episodes 1 --max-steps 20 --format mp4 --size 64 \
    --prefix "$v" --seed 3 --out "$out/media" >/dev/null
done
for m in metra dodont; do
  mkdir -p "$out/$m"
  "$bin/dodont-train" eval random:cheetah --trajectories 4 --goals 0 --out "$out/$m/eval" \
    >"$out/$m/eval.json"
done
printf '%s\n' '{"epoch":1,"train_loss":0.5,"train_accuracy":0.8,"val_loss":0.6,"val_accuracy":0.75,"val_auc":0.8}' \
  >"$out/instruction.jsonl"
printf '0\t1. task experts\n65\tend\n' >"$out/stages.tsv"
python3 "$src/tools/scripts/report.py" "$out" >"$work/summary.txt"
grep -q "instruction network, held-out accuracy / AUC  0.750 / 0.800" "$work/summary.txt" ||
  fail "summary lacks the instruction line: $(cat "$work/summary.txt")"
grep -q "wall time after the build" "$work/summary.txt" || fail "summary lacks the wall time"

# Every image and video of the page, as the browser sees them: a copy of the page with a script
# that waits for each element to load or fail, then writes one line per element into the DOM.
check() {  # prints the browser's lines
  python3 - "$out/report.html" "$out/report.check.html" <<'PY'
import sys
page = open(sys.argv[1]).read()
probe = """<script>
window.addEventListener('load', () => {
  const els = [...document.querySelectorAll('img, video')];
  const res = els.map(() => null);
  const finish = () => {
    if (res.some(r => r === null)) return;
    const p = document.createElement('pre'); p.id = 'dodont-check';
    p.textContent = 'elements ' + els.length + '\\n' + res.join('\\n'); document.body.appendChild(p);
  };
  els.forEach((e, i) => {
    const name = e.tagName.toLowerCase() + ' ' + e.getAttribute('src');
    if (e.tagName === 'IMG') { res[i] = (e.naturalWidth > 0 ? 'ok ' : 'FAIL ') + name; return; }
    const ok = () => { res[i] = 'ok ' + name + ' ' + e.videoWidth + 'x' + e.videoHeight; finish(); };
    const bad = () => { res[i] = 'FAIL ' + name + ' error ' + (e.error && e.error.code); finish(); };
    if (e.readyState >= 2) ok(); else { e.addEventListener('loadeddata', ok); e.addEventListener('error', bad); e.load(); }
  });
  finish();
});
</script>"""
open(sys.argv[2], "w").write(page.replace("</body>", probe + "</body>"))
PY
  timeout 120 chromium --headless --no-sandbox --disable-gpu --allow-file-access-from-files \
    --virtual-time-budget=15000 --dump-dom "file://$out/report.check.html" 2>/dev/null |
    sed -n '/<pre id="dodont-check">/,/<\/pre>/p' | sed 's/<[^>]*>//g'
}
lines=$(check)
echo "$lines"
n=$(echo "$lines" | sed -n 's/^elements //p')
[ -n "$n" ] || fail "the browser never reported every element loaded or failed"
# 4 videos, 2 paths.png
[ "$n" -eq 6 ] || fail "expected 6 images and videos on the page, found $n"
[ "$(echo "$lines" | grep -c '^ok ')" -eq 6 ] || fail "not every image and video loaded"
echo "$lines" | grep -q '^ok video media/dodont_run_0000.mp4 64x64' || fail "skill video not decoded"

# The check can fail: a deleted image is reported.
rm "$out/metra/eval/paths.png"
lines=$(check)
echo "$lines" | grep -q '^FAIL img metra/eval/paths.png' || fail "a missing image went unnoticed: $lines"

# No stage's files: one line, exit 1.
mkdir "$work/empty"
if python3 "$src/tools/scripts/report.py" "$work/empty" 2>"$work/err.txt"; then
  fail "an empty folder gave a report"
fi
[ "$(wc -l <"$work/err.txt")" -eq 1 ] || fail "expected one error line: $(cat "$work/err.txt")"
echo "report_html_test: pass"
