#!/usr/bin/env bash
# A Debian 13 (trixie) root made with debootstrap, for what needs Python 3.13 on a Debian 12
# machine: the cp313 wheel (Blender 5.1+) and the bpy 5.2 test tier. Kept outside the repository
# in ${MESHCOLORS_TRIXIE:-${MESHCOLORS_CACHE:-~/.cache/meshcolors}/trixie}, made once per machine; later calls only
# add missing packages. On a Debian 13 machine nothing of this is needed (the host's python3 is
# 3.13), and scripts/build_wheels.sh does not call it there.
#
#   bash scripts/trixie_root.sh               make/refresh the root, print its path
#   bash scripts/trixie_root.sh run CMD...    run CMD inside it (as root, /proc /dev /sys mounted;
#                                             MESHCOLORS_TRIXIE_BIND=DIR[:DIR...] also mounts the
#                                             host's DIRs at the same paths inside, e.g. the repo)
set -euo pipefail
ROOT=${MESHCOLORS_TRIXIE:-${MESHCOLORS_CACHE:-$HOME/.cache/meshcolors}/trixie}
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo

# Build tools for the wheel, and the libraries the official bpy wheel loads (X11/Wayland/GL
# client libraries; it renders headless, but links them).
PACKAGES=(python3 python3-dev python3-venv python3-pip g++ make cmake libglm-dev ca-certificates
          libx11-6 libxrender1 libxxf86vm1 libxfixes3 libxi6 libxkbcommon0 libsm6 libice6
          libgl1 libegl1 libwayland-client0 libwayland-cursor0 libwayland-egl1 libdecor-0-0
          libxkbcommon-x11-0 libxcursor1 libxinerama1 libxrandr2 libgomp1)

make_root() {
  if [[ ! -x "$ROOT/usr/bin/apt-get" || ! -f "$ROOT/.meshcolors-debootstrap-done" ]]; then
    command -v debootstrap >/dev/null || {
      echo "trixie_root: installing debootstrap"
      $SUDO apt-get update -qq
      DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq debootstrap >/dev/null
    }
    echo "trixie_root: debootstrap trixie into $ROOT (once per machine, a few minutes)"
    $SUDO rm -rf "$ROOT"
    mkdir -p "$(dirname "$ROOT")"
    $SUDO debootstrap --variant=minbase trixie "$ROOT" "$MIRROR" >"$(dirname "$ROOT")/debootstrap.log" 2>&1 || {
      echo "trixie_root: debootstrap failed, last lines of $(dirname "$ROOT")/debootstrap.log:" >&2
      tail -20 "$(dirname "$ROOT")/debootstrap.log" >&2
      exit 1
    }
    $SUDO touch "$ROOT/.meshcolors-debootstrap-done"
  fi
  $SUDO cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
  # The host's CA bundle (a site's TLS proxy may sign with a local CA that only the host trusts).
  [[ -f /etc/ssl/certs/ca-certificates.crt ]] && $SUDO cp /etc/ssl/certs/ca-certificates.crt "$ROOT/etc/host-ca-certificates.crt"
  mount_all
  local missing=()
  for p in "${PACKAGES[@]}"; do
    run_in dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "trixie_root: installing ${missing[*]}"
    run_in apt-get update -qq
    run_in env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

mounted=()
cleanup() {
  local i
  for ((i=${#mounted[@]}-1; i>=0; i--)); do $SUDO umount -l "${mounted[i]}" 2>/dev/null || true; done
  mounted=()
}
trap cleanup EXIT

mount_once() {  # mount-args... dst
  local dst=${@: -1}
  mountpoint -q "$dst" && return 0
  $SUDO mkdir -p "$dst"
  $SUDO mount "$@" && mounted+=("$dst")
}

mount_all() {  # in the main shell (not a pipeline's subshell), so that cleanup sees them
  mount_once -t proc proc "$ROOT/proc"
  mount_once --bind /dev "$ROOT/dev"
  mount_once -t sysfs sys "$ROOT/sys"
  local d
  IFS=: read -r -a binds <<<"${MESHCOLORS_TRIXIE_BIND:-}"
  for d in "${binds[@]}"; do
    [[ -n $d ]] || continue
    d=$(cd "$d" && pwd)
    mount_once --bind "$d" "$ROOT$d"
  done
}

run_in() {
  $SUDO env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
        LANG=C.UTF-8 PIP_CERT=/etc/host-ca-certificates.crt SSL_CERT_FILE=/etc/host-ca-certificates.crt \
        PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_DEFAULT_TIMEOUT=180 chroot "$ROOT" "$@"
}

make_root
if [[ "${1:-}" == run ]]; then
  shift
  run_in "$@"
else
  echo "$ROOT"
fi
