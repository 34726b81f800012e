#!/usr/bin/env bash
# Builds the base image of every Forklane image from Debian's archive, for
# machines that cannot pull from a registry: debootstrap --variant=minbase
# bookworm, brought up to date with bookworm-updates and bookworm-security,
# then `docker import`ed under the name deploy/Dockerfile expects by default
# (debian:bookworm-slim), so that `docker build` and `docker compose up` work
# offline. Where Docker Hub is reachable this script is not needed.
set -euo pipefail

readonly PROGRAM="make-base-image.sh"
NAME="debian:bookworm-slim"
MIRROR=""
SECURITY_MIRROR=""
IF_MISSING=0

usage() {
  cat <<EOF
usage: deploy/make-base-image.sh [--name NAME] [--mirror URL] [--security-mirror URL] [--if-missing]

Builds a minimal Debian 12 (bookworm) image with debootstrap and imports it
into the local Docker engine as NAME (default: $NAME, the default BASE_IMAGE
of deploy/Dockerfile). Use it where no image can be pulled from a registry.
Needs root, debootstrap and a running Docker engine; takes about 2 minutes.

  --name NAME             image name to create (default: $NAME)
  --mirror URL            Debian mirror (default: the first URIs/deb line of
                          /etc/apt/sources.list{,.d/*} naming a .../debian
                          archive, else http://deb.debian.org/debian)
  --security-mirror URL   security archive (default: likewise .../debian-security)
  --if-missing            do nothing when NAME already exists
  -h, --help              this text
EOF
}

die() {
  echo "$PROGRAM: error: $*" >&2
  exit 1
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --name) [[ $# -ge 2 ]] || die "--name needs a value"; NAME="$2"; shift 2 ;;
    --mirror) [[ $# -ge 2 ]] || die "--mirror needs a value"; MIRROR="$2"; shift 2 ;;
    --security-mirror) [[ $# -ge 2 ]] || die "--security-mirror needs a value"; SECURITY_MIRROR="$2"; shift 2 ;;
    --if-missing) IF_MISSING=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

command -v docker >/dev/null || die "docker not found (apt-get install docker.io)"
docker info >/dev/null 2>&1 || die "no Docker engine answers (start dockerd first)"
if [[ $IF_MISSING -eq 1 ]] && docker image inspect "$NAME" >/dev/null 2>&1; then
  echo "$PROGRAM: $NAME already exists"
  exit 0
fi
[[ $(id -u) -eq 0 ]] || die "debootstrap needs root"
command -v debootstrap >/dev/null || die "debootstrap not found (apt-get install debootstrap)"

# The first archive URL of this machine's apt sources whose path ends in
# $1 ("debian" or "debian-security").
source_mirror() {
  local suffix="$1"
  cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources 2>/dev/null |
    grep -Eo "https?://[^ ]+/${suffix}/?( |$)" | head -n 1 | tr -d ' ' | sed 's:/$::' || true
}
[[ -n $MIRROR ]] || MIRROR="$(source_mirror debian)"
[[ -n $MIRROR ]] || MIRROR="http://deb.debian.org/debian"
[[ -n $SECURITY_MIRROR ]] || SECURITY_MIRROR="$(source_mirror debian-security)"
[[ -n $SECURITY_MIRROR ]] || SECURITY_MIRROR="http://deb.debian.org/debian-security"

ROOTFS="$(mktemp -d /tmp/forklane-base.XXXXXX)"
cleanup() {
  # debootstrap may leave proc or sys mounted when it fails half-way.
  umount -R "$ROOTFS/proc" "$ROOTFS/sys" 2>/dev/null || true
  rm -rf --one-file-system "$ROOTFS"
}
trap cleanup EXIT

SECONDS=0
echo "$PROGRAM: debootstrap --variant=minbase bookworm from $MIRROR"
if ! debootstrap --variant=minbase bookworm "$ROOTFS" "$MIRROR" >"$ROOTFS.log" 2>&1; then
  tail -n 20 "$ROOTFS.log" >&2
  rm -f "$ROOTFS.log"
  die "debootstrap failed (mirror $MIRROR; the end of its log is above)"
fi
rm -f "$ROOTFS.log"

cat >"$ROOTFS/etc/apt/sources.list" <<EOF
deb $MIRROR bookworm main
deb $MIRROR bookworm-updates main
deb $SECURITY_MIRROR bookworm-security main
EOF
# As in Debian's own container images: packages installed in a container never
# start their daemons, and apt keeps no downloaded .debs.
printf '#!/bin/sh\nexit 101\n' >"$ROOTFS/usr/sbin/policy-rc.d"
chmod 755 "$ROOTFS/usr/sbin/policy-rc.d"
cat >"$ROOTFS/etc/apt/apt.conf.d/docker-clean" <<'EOF'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache ""; Dir::Cache::srcpkgcache "";
EOF

echo "$PROGRAM: apt-get upgrade from bookworm-updates and bookworm-security"
if ! chroot "$ROOTFS" /bin/sh -c \
  'apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get -y -qq upgrade && apt-get clean' \
  >"$ROOTFS.log" 2>&1; then
  tail -n 20 "$ROOTFS.log" >&2
  rm -f "$ROOTFS.log"
  die "apt-get upgrade in the new root failed (the end of its log is above)"
fi
rm -f "$ROOTFS.log"
rm -rf "$ROOTFS"/var/lib/apt/lists/* "$ROOTFS"/var/cache/apt/archives/*.deb "$ROOTFS"/var/log/*.log

echo "$PROGRAM: docker import as $NAME"
tar --numeric-owner -C "$ROOTFS" -c . |
  docker import --change 'CMD ["bash"]' --message "forklane: debootstrap minbase bookworm ($MIRROR)" - "$NAME" >/dev/null
echo "$PROGRAM: $NAME built in ${SECONDS}s ($(docker image inspect -f '{{.Size}}' "$NAME" | awk '{printf "%.0f MB", $1 / 1e6}'))"
