#!/usr/bin/env bash
# Runs the installed sim, daemon and babblectl under the file-system view
# that deploy/systemd/babbled.service asks systemd for, emulated with a
# private mount namespace (unshare -m) and an unprivileged user (nobody
# standing in for the service user babble):
#   ProtectSystem=strict  every mount read-only except /dev, /proc, /sys
#   ReadWritePaths=       the unit's paths, writable (/tmp/iceoryx2)
#   StateDirectory=babble /var/lib/babble writable, owned by the user
#   ProtectHome=yes       /home, /root, /run/user inaccessible
#   PrivateTmp=no         the host's /tmp (read-only but visible)
#   User=babble           setpriv to uid/gid 65534; $HOME=/var/lib/babble
# plus tmpfiles.d/babble.conf (/tmp/iceoryx2 owned by the user, 0750).
# /dev/shm and /tmp/iceoryx2 are fresh for the run, so nothing leaks out.
#
# usage: sandboxed-run.sh STAGE PREFIX OUT
#   STAGE   an install.sh --destdir tree; PREFIX  service-name prefix;
#   OUT     directory for the results (written from outside the sandbox)
set -euo pipefail
stage="$1" prefix="$2" out="$3"
unit="$stage/etc/systemd/system/babbled.service"
for want in ProtectSystem=strict ProtectHome=yes PrivateTmp=no StateDirectory=babble; do
  grep -qx "$want" "$unit" || { echo "unit lacks $want: this emulation no longer matches it" >&2; exit 1; }
done
rw_paths="$(sed -n 's/^ReadWritePaths=//p' "$unit")"
[ "$rw_paths" = /tmp/iceoryx2 ] || { echo "ReadWritePaths changed to '$rw_paths': update this emulation" >&2; exit 1; }
mkdir -p /tmp/iceoryx2 "$out"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
# Writable from inside: the results directory is bound into the state dir.
chmod 0777 "$out"

unshare -m bash -euo pipefail -c '
stage="$1" prefix="$2" out="$3" scratch="$4"
mount --make-rprivate /
uid=65534
install -d -o $uid -g $uid -m 0750 "$scratch/iox"
mount --bind "$scratch/iox" /tmp/iceoryx2
mount -t tmpfs -o mode=1777 tmpfs /dev/shm
mount -t tmpfs -o mode=0755 tmpfs /var/lib
install -d -o $uid -g $uid -m 0750 /var/lib/babble
mount --bind "$out" /var/lib/babble
for d in /home /root /run/user; do
  [ -d "$d" ] && mount -t tmpfs -o mode=000 tmpfs "$d"
done
# ProtectSystem=strict: remount everything else read-only.
keep="^/(dev|proc|sys)(/|$)|^/tmp/iceoryx2$|^/var/lib/babble$|^/var/lib$|^/home$|^/root$|^/run/user$"
awk "{print \$2}" /proc/self/mounts | sort -u | while read -r m; do
  m="$(printf "%b" "$m")"
  if ! [[ "$m" =~ $keep ]]; then
    mount -o remount,bind,ro "$m" 2>/dev/null || true
  fi
done
if touch /tmp/babble-sandbox-probe 2>/dev/null || touch /etc/babble-sandbox-probe 2>/dev/null; then
  echo "the emulated ProtectSystem=strict left / writable" >&2; exit 1
fi
# A command line prefix, not a function: "${as_user[@]}" prog & makes $!
# the program itself (setpriv and env exec it), so kill reaches it.
as_user=(setpriv --reuid=$uid --regid=$uid --clear-groups
  env -i PATH=/usr/bin:/bin HOME=/var/lib/babble STATE_DIRECTORY=/var/lib/babble RUST_LOG=info)
bin="$stage/usr/local/bin"
conf="$stage/etc/babble/babbled.toml"
"${as_user[@]}" "$bin/babbled" --config "$conf" --check-config > /var/lib/babble/check.txt
# Whatever ends this script, no child outlives it (a child holding the
# output pipes would leave the test waiting instead of failing).
sim= daemon=
trap '\''kill -KILL -- ${sim:+-$sim} ${daemon:+-$daemon} 2>/dev/null || true'\'' EXIT
# 4 lockstep epochs take seconds; a program still running after 150 s is
# killed. Each timeout leads its own process group (the program included)
# and passes SIGTERM on to the program.
timeout -s KILL 150 "${as_user[@]}" "$bin/babble-sim" serve --config "$conf" --prefix "$prefix" --lockstep \
  2> /var/lib/babble/sim.log &
sim=$!
timeout -s KILL 150 "${as_user[@]}" "$bin/babbled" --config "$conf" --prefix "$prefix" --lockstep --max-epochs 4 \
  --status-out /var/lib/babble/final-status.json 2> /var/lib/babble/daemon.log &
daemon=$!
ok=0
for _ in $(seq 1 300); do
  if "${as_user[@]}" "$bin/babblectl" --prefix "$prefix" --json status > /var/lib/babble/status.json 2>/dev/null; then
    ok=1; break
  fi
  sleep 0.1
done
echo "$ok" > /var/lib/babble/babblectl-ok
# root (not the service user) is turned away
if "$bin/babblectl" --prefix "$prefix" --json status > /dev/null 2> /var/lib/babble/root-babblectl.err; then
  echo 0 > /var/lib/babble/root-refused
else
  echo $? > /var/lib/babble/root-refused
fi
rc=0; wait $daemon || rc=$?; echo $rc > /var/lib/babble/daemon-rc
kill -TERM $sim
rc=0; wait $sim || rc=$?; echo $rc > /var/lib/babble/sim-rc
ls -la /var/lib/babble > /var/lib/babble/state-listing.txt
' sandbox "$stage" "$prefix" "$out" "$scratch"
