# Shared set-up of run.sh and test.sh (sourced, not run): installs missing
# Debian packages when run as root, then configures and builds with CMake.
# Usage: parterra_setup <preset> [target...]

PARTERRA_PACKAGES="cmake ninja-build g++ ccache pkg-config libgdal-dev gdal-bin libglfw3-dev libosmesa6-dev \
libglm-dev libopenmpi-dev openmpi-bin libgeographiclib-dev libstb-dev libgtest-dev libbenchmark-dev xvfb \
liblz4-dev libzstd-dev zlib1g-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev clang-format clang-tidy \
python3 python3-matplotlib ffmpeg time help2man libtinygltf-dev"

parterra_install_packages() {
  local missing=()
  for p in $PARTERRA_PACKAGES; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    echo "parterra: missing Debian packages: ${missing[*]} (run as root, or: sudo apt-get install ${missing[*]})" >&2
    return 1
  fi
  echo "parterra: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

parterra_setup() {
  local preset=$1
  shift
  parterra_install_packages
  cmake --preset "$preset" >/dev/null
  if [ $# -gt 0 ]; then
    cmake --build --preset "$preset" --target "$@"
  else
    cmake --build --preset "$preset"
  fi
}
