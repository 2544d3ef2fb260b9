#!/usr/bin/env bash
# Installs the npm packages of the editor's page (and its browser test) and of the recording
# checker, exactly as pinned by their package-lock.json files. Idempotent: nothing is
# fetched when node_modules already matches the lock file. Called by bootstrap.sh.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# Each folder with a package-lock.json: the page (and its browser test), the recording checker,
# the Foxglove client of tbt-foxglove's test.
for dir in "$root/services/editor/web" "$root/tests/recorder/mcap_check" "$root/tests/foxglove/client"; do
  [[ -f $dir/package-lock.json ]] || continue
  stamp=$dir/node_modules/.tbt-lock-sha256
  sha=$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)
  if [[ "$(cat "$stamp" 2>/dev/null || true)" == "$sha" ]]; then
    echo "web_setup: npm packages of ${dir#$root/} present"
    continue
  fi
  echo "web_setup: npm ci in ${dir#$root/}"
  (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
  echo "$sha" >"$stamp"
done
