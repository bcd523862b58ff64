#!/usr/bin/env bash
# A PNG screenshot of a report.html (or any local page) in headless Chromium with the network
# shut off: a proxy on a closed loopback port and a host resolver that resolves nothing, so
# the page shows only what it carries inline.
#
#   tools/screenshot-report.sh REPORT.html OUT.png [WIDTH [HEIGHT]]
#
# WIDTH x HEIGHT is the browser window (default 1280 x 1800, the report's first screens);
# the screenshot is of that window, so give a HEIGHT that covers the page to capture all of it.
# Needs Debian's chromium (apt-get install chromium). Exit 2 for bad arguments, 3 when no
# Chromium is installed, 1 when Chromium fails.
set -euo pipefail

if [ $# -lt 2 ] || [ $# -gt 4 ]; then
  echo "usage: $0 REPORT.html OUT.png [WIDTH [HEIGHT]]" >&2
  exit 2
fi
html=$1
out=$2
width=${3:-1280}
height=${4:-1800}
if [ ! -f "$html" ]; then
  echo "$0: no such file: $html" >&2
  exit 2
fi
case "$width$height" in
  *[!0-9]*) echo "$0: WIDTH and HEIGHT must be whole numbers of pixels" >&2; exit 2 ;;
esac

browser=""
for candidate in chromium chromium-browser; do
  if command -v "$candidate" > /dev/null 2>&1; then
    browser=$candidate
    break
  fi
done
if [ -z "$browser" ]; then
  echo "$0: chromium is not installed (Debian: apt-get install chromium)" >&2
  exit 3
fi

# A profile of its own, so screenshots taken at the same time do not share one.
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
page=$(realpath "$html")
target=$(realpath -m "$out")
rm -f "$target"

if ! "$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars \
  --user-data-dir="$profile" --no-first-run --disable-extensions --disable-sync \
  --disable-background-networking --disable-component-update \
  --proxy-server=127.0.0.1:9 --host-resolver-rules="MAP * ~NOTFOUND" \
  --force-device-scale-factor=1 \
  --window-size="$width,$height" --screenshot="$target" "file://$page" \
  > "$profile/log" 2>&1; then
  cat "$profile/log" >&2
  exit 1
fi
if [ ! -s "$target" ]; then
  echo "$0: chromium wrote no screenshot" >&2
  cat "$profile/log" >&2
  exit 1
fi
