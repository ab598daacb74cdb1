#!/usr/bin/env bash
# What the end-to-end checks install, fetched once and early: .ci/run starts this in the
# background while the crate builds, and waits for it before the first check that needs
# it. Each check still installs what it finds missing, so a failure here costs time, not
# correctness. Debian packages: OMPL and g++ (cpp-e2e), Slurm, munge, ompl-demos and sqlite3
# (slurm-e2e), python3-venv. Python: the shared venv of ipc-e2e and mcap-e2e with its
# packages, and pip's cache warmed with what python-e2e installs into its fresh venv.
set -euo pipefail

VENV="${IPC_E2E_VENV:-${TMPDIR:-/tmp}/roadmap-monitor-ipc-venv}"
say() { printf '[prepare %3ss] %s\n' "$SECONDS" "$*"; }

export DEBIAN_FRONTEND=noninteractive
packages=(libompl-dev g++ slurmctld slurmd slurm-client munge ompl-demos sqlite3 python3-venv)
missing=()
for p in "${packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
    say "apt: ${missing[*]}"
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
say "apt done"

[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/pip" install --quiet --disable-pip-version-check ompl==2.0.1 iceoryx2==0.10.0 mcap==1.6.0
say "venv done"
# python-e2e's fresh venv then installs these from pip's cache.
"$VENV/bin/pip" download --quiet --disable-pip-version-check --dest "$(mktemp -d)" \
    "maturin>=1.16,<2" "pytest>=7" "numpy>=1.21" pip
say "pip cache warm"
