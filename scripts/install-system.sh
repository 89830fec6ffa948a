#!/usr/bin/env bash
# Installs the Vulkan loader and Mesa's lavapipe (>= 24.3) so SAPIEN can render without a GPU.
# Idempotent: does nothing when a recent enough lavapipe is already installed.
set -euo pipefail

required="24.3"
installed=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
if [ -n "$installed" ] && dpkg --compare-versions "$installed" ge "$required" \
   && dpkg-query -W libvulkan1 >/dev/null 2>&1; then
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  SUDO=sudo
else
  SUDO=
fi

. /etc/os-release
suite_args=()
if [ "${VERSION_CODENAME:-}" = "bookworm" ]; then
  # Debian 12 ships Mesa 22.3, too old for SAPIEN: take Mesa from bookworm-backports.
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    echo "deb http://deb.debian.org/debian bookworm-backports main" \
      | $SUDO tee /etc/apt/sources.list.d/afford-data-backports.list >/dev/null
  fi
  suite_args=(-t bookworm-backports)
fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
  "${suite_args[@]}" mesa-vulkan-drivers libvulkan1 libegl1 libgl1 >/dev/null
installed=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers)
if ! dpkg --compare-versions "$installed" ge "$required"; then
  echo "error: mesa-vulkan-drivers $installed installed, SAPIEN needs lavapipe >= $required" >&2
  exit 1
fi
