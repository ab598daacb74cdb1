#!/usr/bin/env bash
# What the end-to-end checks install, fetched early: .ci/run starts `prepare.sh system`
# in the background while the crate builds and tests, then `prepare.sh python` (which
# upgrades Python itself on an older image, so never beside the tests), and waits before the
# first check that needs them. Each check still installs what it finds missing, so a
# failure here costs time, not correctness.
#   system: OMPL and g++ (cpp-e2e), Slurm, munge, ompl-demos and sqlite3 (slurm-e2e);
#   python: python3-venv, the shared venv of ipc-e2e and mcap-e2e with its packages, and
#           pip's cache warmed with what python-e2e installs into its fresh venv.
set -euo pipefail
VENV="${IPC_E2E_VENV:-${TMPDIR:-/tmp}/roadmap-monitor-ipc-venv}"
say() { printf '[prepare %3ss] %s\n' "$SECONDS" "$*"; }
export DEBIAN_FRONTEND=noninteractive

apt_install() {
    local missing=()
    for p in "$@"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
    if [ ${#missing[@]} -gt 0 ]; then
        say "apt: ${missing[*]}"
        apt-get update -qq
        apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    fi
}

case "${1:-}" in
    system)
        apt_install libompl-dev g++ slurmctld slurmd slurm-client munge ompl-demos sqlite3
        say "system packages done"
        ;;
    python)
        apt_install python3-venv
        [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
        "$VENV/bin/pip" install --quiet --disable-pip-version-check ompl==2.0.1 iceoryx2==0.10.0 mcap==1.6.0
        # python-e2e's fresh venv then installs these from pip's cache.
        "$VENV/bin/pip" download --quiet --disable-pip-version-check --dest "$(mktemp -d)" \
            "maturin>=1.16,<2" "pytest>=7" "numpy>=1.21" pip
        say "python done"
        ;;
    *)
        echo "usage: prepare.sh system|python" >&2
        exit 2
        ;;
esac
