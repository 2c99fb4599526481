#!/usr/bin/env bash
# Removes the vcan interfaces scripts/vcan-up.sh created. Needs root.
set -euo pipefail
count=${1:-4}
for i in $(seq 0 $((count - 1))); do
  ip link del dev "vcan$i" 2>/dev/null || true
done
