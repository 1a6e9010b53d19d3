#!/usr/bin/env bash
# Sets up (packages + Release build) and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
build/bin/softmpc model --q 0.3,0.1,-0.2,0.4
