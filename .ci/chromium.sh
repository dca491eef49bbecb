#!/usr/bin/env bash
# Print the path of a headless-capable Chromium for the report test, installing Debian's
# chromium package when the machine lacks one. Prints nothing (and the test skips,
# saying why) if it cannot be had here.
set -u
for b in chromium chromium-browser google-chrome; do
    if command -v "$b" >/dev/null 2>&1; then command -v "$b"; exit 0; fi
done
(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
    >/dev/null 2>&1 || exit 0
command -v chromium 2>/dev/null || true
