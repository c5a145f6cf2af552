#!/usr/bin/env bash
# Installs, from Debian 12 packages, exactly the build and test dependencies that are
# missing. Quiet and harmless when everything is present. Run as root or with sudo.
# --peers also installs what the peer baselines of docs/PERFORMANCE.md need (ns-3 for
# ../shared/peers/ns3_*.sh); neither the build nor the tests use it.
set -euo pipefail
pkgs=(
  g++ cmake ninja-build pkg-config git ccache
  libeigen3-dev coinor-libipopt-dev libboost-dev
  libprotobuf-dev protobuf-compiler
  libsqlite3-dev sqlite3
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev
  clang libclang-rt-14-dev
  python3 python3-numpy python3-matplotlib python3-pytest python3-pandas
  pybind11-dev python3-dev python3-pybind11
  chromium chromium-driver python3-selenium
)
[[ ${1:-} == --peers ]] && pkgs+=(libns3-dev)
missing=()
for p in "${pkgs[@]}"; do
  st=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ $st == "install ok installed" ]] || missing+=("$p")
done
((${#missing[@]})) || exit 0
echo "setup-debian: installing ${missing[*]}" >&2
sudo=()
[[ $(id -u) -eq 0 ]] || sudo=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup-debian: done" >&2
