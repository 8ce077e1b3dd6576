#!/bin/sh
# vcan-setup.sh [vcanN] - make a virtual SocketCAN interface for adhesion-edge (default vcan0).
#
# Loads the SocketCAN modules (can, can_raw, can_bcm, vcan), creates the interface if it is not
# there yet and brings it up. Idempotent: running it again on an interface that is already up
# changes nothing and exits 0. For a gateway's real CAN port use systemd-networkd or
#   ip link set can0 up type can bitrate 1000000
# instead; this script is for vcan (integration tests, replaying logs with canplayer).
#
# Exit codes:
#   0  the interface exists and is up (created now or already there)
#   1  usage error (bad interface name)
#   2  not root / no CAP_NET_ADMIN, and the interface does not exist or is down
#   3  the kernel has no SocketCAN or no vcan (module missing, e.g. a cloud or container kernel)
#   4  `ip` failed for another reason (message printed)
#   5  `ip` (iproute2 or busybox) not found
set -u

IFACE=${1:-vcan0}
case "$IFACE" in
  vcan[0-9]|vcan[0-9][0-9]|vcan[0-9][0-9][0-9]) ;;
  -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  *) echo "vcan-setup: interface name must be vcanN (N = 0..999), got '$IFACE'" >&2; exit 1 ;;
esac

say() { echo "vcan-setup: $*"; }
err() { echo "vcan-setup: $*" >&2; }

if ! command -v ip >/dev/null 2>&1; then
  err "'ip' not found; install iproute2"
  exit 5
fi

is_up() {
  # "UP" inside the <...> flags of `ip link show`; works with iproute2 and busybox ip
  ip link show "$IFACE" 2>/dev/null | head -n1 | grep -q '[<,]UP[,>]'
}
exists() { ip link show "$IFACE" >/dev/null 2>&1; }

if exists && is_up; then
  say "$IFACE is already up; nothing to do"
  exit 0
fi

if [ "$(id -u)" != 0 ]; then
  if exists; then
    err "$IFACE exists but is down; bringing it up needs root: sudo $0 $IFACE"
  else
    err "creating $IFACE needs root (CAP_NET_ADMIN): sudo $0 $IFACE"
  fi
  exit 2
fi

# Modules: absent modprobe or built-in drivers are fine; what matters is whether the
# kernel then knows the vcan link type, which `ip link add` tells us below.
if command -v modprobe >/dev/null 2>&1; then
  for m in can can_raw can_bcm vcan; do
    modprobe "$m" 2>/dev/null || say "note: modprobe $m failed (built in, or not available)"
  done
fi

if ! exists; then
  out=$(ip link add dev "$IFACE" type vcan 2>&1)
  rc=$?
  if [ $rc != 0 ]; then
    case "$out" in
      *"Unknown device type"*|*"not supported"*|*"Operation not supported"*)
        err "this kernel has no vcan support (ip said: $out)."
        err "Install the kernel's modules package (e.g. Debian linux-image-amd64, not the cloud kernel)"
        err "or enable CONFIG_CAN, CONFIG_CAN_RAW and CONFIG_CAN_VCAN."
        exit 3 ;;
      *"File exists"*) ;;  # created concurrently by someone else: fine
      *"Operation not permitted"*)
        err "ip link add $IFACE: not permitted (need CAP_NET_ADMIN): $out"
        exit 2 ;;
      *)
        err "ip link add dev $IFACE type vcan failed: $out"
        exit 4 ;;
    esac
  else
    say "created $IFACE"
  fi
fi

# vcan has no bitrate; a 72-byte MTU (CAN FD) lets the same interface carry FD frames too.
ip link set dev "$IFACE" mtu 72 2>/dev/null || true
if ! out=$(ip link set dev "$IFACE" up 2>&1); then
  err "ip link set $IFACE up failed: $out"
  exit 4
fi
if ! is_up; then
  err "$IFACE is not up after 'ip link set up'"
  exit 4
fi
say "$IFACE is up"
exit 0
