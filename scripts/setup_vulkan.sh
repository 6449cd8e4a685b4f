#!/usr/bin/env bash
# Installs a CPU Vulkan driver (Mesa lavapipe 25.x from bookworm-backports) into .vulkan/
# without touching /etc/apt. Debian bookworm's own lavapipe (22.3) lacks a feature SAPIEN
# needs ("descriptorBindingPartiallyBound"), so the backports build is required.
# Writes .vulkan/lvp_icd.json; export VK_ICD_FILENAMES to it (the Makefile does).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
dest="$root/.vulkan"
icd="$dest/lvp_icd.json"
[ -f "$icd" ] && [ -f "$dest/libvulkan_lvp.so" ] && exit 0
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/lists/partial" "$work/archives/partial" "$work/sources.d" "$dest"
cat > "$work/sources.d/backports.sources" <<SRC
Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm-backports
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
apt_opts=(-o "Dir::Etc::sourcelist=/dev/null" -o "Dir::Etc::sourceparts=$work/sources.d"
          -o "Dir::State::Lists=$work/lists" -o "Dir::Cache::archives=$work/archives"
          -o "APT::Architecture=amd64" -o "Debug::NoLocking=1")
echo "[setup] fetching mesa-vulkan-drivers from bookworm-backports" >&2
apt-get "${apt_opts[@]}" update -qq
(cd "$work" && apt-get "${apt_opts[@]}" download -qq mesa-vulkan-drivers/bookworm-backports)
dpkg-deb -x "$work"/mesa-vulkan-drivers_*.deb "$work/x"
cp "$(find "$work/x" -name libvulkan_lvp.so | head -n1)" "$dest/libvulkan_lvp.so"
cat > "$icd" <<JSON
{"file_format_version": "1.0.0",
 "ICD": {"library_path": "$dest/libvulkan_lvp.so", "api_version": "1.3.0"}}
JSON
echo "[setup] CPU Vulkan driver ready: $icd" >&2
