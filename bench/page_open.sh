#!/usr/bin/env bash
# The HTML report of a 10k-vertex rig with 100 examples (bench/html_bench.cc):
# its size, and how long headless Chromium takes to show it, 5 times each:
#  - "scene drawn": the page's own clock (performance.now(), from navigation)
#    when the viewer has decoded the data, built the mesh and rendered it
#    (read from the page's state; real time, no --virtual-time-budget);
#  - "screenshot": the whole chromium process that loads the page and saves a
#    screenshot, start-up and exit included, next to the same for an empty page.
# Needs build/bench/bench and chromium.
#   bash bench/page_open.sh [PAGE.html]
set -euo pipefail
cd "$(dirname "$0")/.."
page=${1:-/tmp/skinfit_page_10k.html}
SKINFIT_BENCH_PAGE=$page ./build/bench/bench --benchmark_filter=HtmlReport --benchmark_counters_tabular=true
echo "page: $page, $(stat -c %s "$page") bytes"
profile=$(mktemp -d)
empty=$(mktemp --suffix=.html)
echo '<!DOCTYPE html><html><body>empty</body></html>' >"$empty"
browse() {
  chromium --headless --no-sandbox --disable-gpu --use-angle=swiftshader --enable-unsafe-swiftshader \
    --user-data-dir="$profile" --window-size=1280,800 "$@" 2>/dev/null
}
seconds() {
  local start end
  start=$(date +%s.%N)
  browse --screenshot="$profile/shot.png" "$1" >/dev/null
  end=$(date +%s.%N)
  echo "$end - $start" | bc
}
for i in 1 2 3 4 5; do
  dom=$(browse --dump-dom "file://$(realpath "$page")#selftest")
  ready=$(grep -o '"ready_ms":[0-9.]*' <<<"$dom" | tail -1 | cut -d: -f2)
  echo "open $i: scene drawn ${ready:-?} ms after navigation; screenshot $(seconds "file://$(realpath "$page")") s" \
       "(empty page $(seconds "file://$empty") s)"
  echo "        $(grep -o '"timings_ms":{[^}]*}' <<<"$dom" | tail -1)"
done
rm -rf "$profile" "$empty"
