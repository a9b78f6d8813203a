#!/usr/bin/env bash
# The paper's full MTCT sweep (Wang et al. 2022, Figs. 6-7) through the REST API of a running
# `fraglam serve`: N50 = 10, 45, 80, 115, 150 x cracks aligned/offset x adhesion
# calibrated/shared_nodes at paper resolution (20 cases, 50 mm). Submits the sweep, polls it until
# no case is queued or running, writes the sweep (cases, metrics, modulus_curves = Fig. 7 as
# data) and the stress-strain curves (Fig. 6 as data) into OUT_DIR, and prints the wall time.
#
# Usage: scripts/paper_sweep.sh [OUT_DIR]        (default OUT_DIR: paper-sweep)
#   FRAGLAM_URL   server address (default http://127.0.0.1:8080)
#   POLL_S        seconds between polls (default 2)
#   RESOLUTION, DISPLACEMENT_MM   override the paper's (default paper, 50) for a quick smoke test
# Needs curl; jq (or python3) only to split modulus_curves.json out of sweep.json.
# A second run of the same sweep is answered from the result cache in well under a second.
set -euo pipefail

url=${FRAGLAM_URL:-http://127.0.0.1:8080}
out=${1:-paper-sweep}
poll=${POLL_S:-2}
resolution=${RESOLUTION:-paper}
displacement=${DISPLACEMENT_MM:-50}
mkdir -p "$out"

grid='{"name": "paper sweep (Wang et al. 2022, Figs. 6-7)",
       "n50": [10, 45, 80, 115, 150],
       "cracks": ["aligned", "offset"],
       "adhesion": ["calibrated", "shared_nodes"],
       "base": {"test": "mtct", "resolution": "'"$resolution"'", "displacement_mm": '"$displacement"'}}'

now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
secs() { local ms=$(( $(now_ms) - start )); printf '%d.%d' $(( ms / 1000 )) $(( ms % 1000 / 100 )); }
start=$(now_ms)
reply=$(curl -sS --fail-with-body -X POST "$url/api/sweeps" -H 'content-type: application/json' -d "$grid") || {
  echo "submitting the sweep failed: $reply" >&2
  exit 1
}
id=$(printf '%s' "$reply" | grep -o '"id":[0-9]*' | head -n 1 | cut -d: -f2)
cached=$(printf '%s' "$reply" | grep -o '"cached":[0-9]*' | cut -d: -f2)
[ -n "$id" ] || { echo "no sweep id in the reply: $reply" >&2; exit 1; }
echo "sweep $id submitted ($resolution resolution, to $displacement mm): 20 cases ($cached from the cache); polling $url/api/sweeps/$id every ${poll}s"

count() { printf '%s' "$counts" | grep -o "\"$1\":[0-9]*" | cut -d: -f2; }
while :; do
  body=$(curl -sS --fail-with-body "$url/api/sweeps/$id")
  counts=$(printf '%s' "$body" | grep -o '"counts":{[^}]*}')
  q=$(count queued) r=$(count running) d=$(count done) f=$(count failed) c=$(count cancelled)
  printf '%7ss  queued %2s  running %2s  done %2s  failed %2s  cancelled %2s\n' "$(secs)" "$q" "$r" "$d" "$f" "$c"
  [ "$q" -eq 0 ] && [ "$r" -eq 0 ] && break
  sleep "$poll"
done
wall=$(secs)

printf '%s\n' "$body" >"$out/sweep.json"
curl -sS --fail-with-body "$url/api/sweeps/$id/curves" -o "$out/curves.json"
if command -v jq >/dev/null; then
  jq '.modulus_curves' "$out/sweep.json" >"$out/modulus_curves.json"
elif command -v python3 >/dev/null; then
  python3 -c 'import json,sys; json.dump(json.load(open(sys.argv[1]))["modulus_curves"], sys.stdout, indent=1)' \
    "$out/sweep.json" >"$out/modulus_curves.json"
fi
echo "files: $out/sweep.json (cases, metrics, modulus_curves), $out/curves.json$( [ -f "$out/modulus_curves.json" ] && echo ", $out/modulus_curves.json")"
printf 'paper sweep: %s done, %s failed, %s cancelled in %s s wall\n' "$d" "$f" "$c" "$wall"
[ "$f" -eq 0 ] && [ "$c" -eq 0 ]
