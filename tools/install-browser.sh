#!/usr/bin/env bash
# Debian's chromium for the report's browser test (tests/test_study.py, playwright drives it headless).
# `sudo bash tools/install-browser.sh`; .ci/run calls it. Idempotent.
set -euo pipefail
if command -v chromium > /dev/null; then
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -q > /dev/null
apt-get install -y -q --no-install-recommends chromium > /dev/null
command -v chromium
