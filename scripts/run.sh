#!/usr/bin/env bash
# The README's main command: set up (idempotent), then run the main job on the embedded default
# blade: the four nodes as separate processes over DDS, the report in out/ (or $1).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
source scripts/env.sh
exec "$ROOT/install/roboturb_bringup/lib/roboturb_bringup/main_job" --out "${1:-out}" "${@:2}"
