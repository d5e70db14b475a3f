#!/usr/bin/env bash
# Opens the figures page in a real headless browser (Debian's chromium, installed when missing)
# and fails unless every image decoded and every link points at an existing file; writes a
# screenshot beside the page. A test outside the default run: make test-page.
#   scripts/check-page.sh [PAGE] (default data/figures/index.html)
set -euo pipefail
page=$(realpath "${1:-data/figures/index.html}")
[ -f "$page" ] || { echo "check-page: $page: no such page (make figures first)" >&2; exit 3; }
if ! command -v chromium >/dev/null; then
  echo "check-page: installing chromium" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi
dir=$(dirname "$page")
flags=(--headless --no-sandbox --disable-gpu --allow-file-access-from-files --virtual-time-budget=15000)
dom=$(chromium "${flags[@]}" --dump-dom "file://$page" 2>/dev/null)
chromium "${flags[@]}" --window-size=1280,2400 --screenshot="$dir/index-screenshot.png" "file://$page" >/dev/null 2>&1
status=0
check=$(grep -o 'id="image-check">images loaded: [^<]*' <<<"$dom" | sed 's/^id="image-check">//' || true)
if [ -z "$check" ]; then
  echo "check-page: the page did not report its images (its script did not run)" >&2; status=1
else
  read -r _ _ ok _ total _ <<<"$check"
  total=${total%;}
  echo "check-page: $check" >&2
  { [ "$ok" = "$total" ] && [ "$total" -gt 0 ]; } || status=1
fi
# Every local link and image source must exist beside the page.
while read -r ref; do
  case $ref in http*|\#*|"") continue ;; esac
  [ -e "$dir/$ref" ] || { echo "check-page: broken link: $ref" >&2; status=1; }
done < <(grep -oE '(href|src)="[^"]*"' <<<"$dom" | sed -E 's/^(href|src)="//; s/"$//' | sort -u)
[ $status = 0 ] && echo "check-page: $page: every image loads, no broken link (screenshot: $dir/index-screenshot.png)" >&2
exit $status
