#!/usr/bin/env bash
# Browser tests drive Debian's Chromium through Playwright (Playwright's own browser download
# cannot work on machines without general internet). Install it from Debian's packages if absent.
set -euo pipefail
if [ -x /usr/bin/chromium ]; then exit 0; fi
echo "Installing Debian's chromium package for the browser tests..."
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
if ! command -v apt-get >/dev/null; then
  echo "apt-get not found: install Chromium at /usr/bin/chromium yourself; the browser tests skip without it." >&2
  exit 0
fi
$SUDO apt-get update -qq || true
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null || {
  echo "Could not install chromium; the browser tests will skip." >&2; exit 0; }
