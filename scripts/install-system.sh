#!/usr/bin/env bash
# System packages afford-data needs: the Vulkan loader and Mesa's lavapipe (>= 24.3) so SAPIEN can render
# without a GPU, the GL/EGL libraries SAPIEN links, and libusb (open3d's wheel links it).
# Idempotent: does nothing when everything is installed at a recent enough version.
set -euo pipefail

required_mesa="24.3"
packages=(mesa-vulkan-drivers libvulkan1 libegl1 libgl1 libusb-1.0-0)

mesa_ok() {
  local version
  version=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  [ -n "$version" ] && dpkg --compare-versions "$version" ge "$required_mesa"
}

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if [ ${#missing[@]} -eq 0 ] && mesa_ok; then
  exit 0
fi

SUDO=
[ "$(id -u)" -eq 0 ] || SUDO=sudo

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
echo "installing system packages: ${packages[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
  "${suite_args[@]}" "${packages[@]}" >/dev/null
if ! mesa_ok; then
  echo "error: mesa-vulkan-drivers $(dpkg-query -W -f='${Version}' mesa-vulkan-drivers) installed;" \
       "SAPIEN needs lavapipe >= $required_mesa" >&2
  exit 1
fi
