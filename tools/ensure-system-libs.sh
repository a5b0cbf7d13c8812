#!/usr/bin/env bash
# Installs the few shared libraries the Python wheels need but do not ship
# (open3d loads libusb-1.0 at import). Installs with apt-get when running as root;
# otherwise names exactly what to install and fails. Optional tools (iptables, for the
# network-fault tests, which skip without it) are installed only as root, never required.
set -euo pipefail
missing=()
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || missing+=(libusb-1.0-0)
for tool in "$@"; do
  case "$tool" in
    docker-compose) command -v docker-compose >/dev/null 2>&1 || missing+=(docker-compose) ;;
    iptables)
      if ! command -v iptables >/dev/null 2>&1 && [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
        missing+=(iptables)
      fi ;;
  esac
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing system packages: ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
else
  echo "missing system packages: ${missing[*]}" >&2
  echo "install them with: sudo apt-get install ${missing[*]}" >&2
  exit 1
fi
