#!/usr/bin/env bash
# Run the test suite. As root, inside a private network namespace with only loopback up, so
# no DDS packet can leave the machine (shared memory still works: the IPC namespace is kept).
# Afterwards, Fast DDS shared-memory files that no living process owns are removed.
set -uo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" = 0 ] && [ -z "${L3_NO_NETNS:-}" ] && unshare -n true 2>/dev/null; then
  unshare -n bash -c 'ip link set lo up && exec python -m pytest "$@"' bash "$@"
else
  python -m pytest "$@"
fi
status=$?
python -c 'from l3_common.shm import clean_stale_shm; clean_stale_shm()' || true
exit $status
