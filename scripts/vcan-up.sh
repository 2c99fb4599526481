#!/usr/bin/env bash
# Creates vcan0..vcan3 (MTU 72, so CAN FD works) on a host whose kernel has vcan. Needs root.
# Where the kernel has no CAN at all, scripts/vcan-vm runs the vcan tests in a VM instead.
set -euo pipefail
count=${1:-4}
modprobe vcan 2>/dev/null || true
for i in $(seq 0 $((count - 1))); do
  iface="vcan$i"
  if ! ip link show "$iface" >/dev/null 2>&1; then
    ip link add dev "$iface" type vcan
  fi
  ip link set "$iface" mtu 72
  ip link set "$iface" up
done
