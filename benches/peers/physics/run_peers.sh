#!/bin/bash
# Peer physics benchmark: pybullet and MuJoCo drive the same cylinder robot with the same command
# schedule through the peer box house, then `cargo bench --bench physics_step` measures ours and
# prints the ratios, all in one run (nothing else should be running).
#
# The two Python scripts beside this file are copies of /work/shared/peers/bench_pybullet_physics.py
# and bench_mujoco_physics.py (shared/ is read-only in CI); the only change is where they read the
# box house and write their results JSON.
#
#   bash benches/peers/physics/run_peers.sh            # venv + peers + our bench
#   PEERS_ONLY=1 bash benches/peers/physics/run_peers.sh
#   RUNS=5 STEPS=36000 (defaults of the peer scripts)
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
VENV="${VENV:-$HERE/.venv-peers}"
export BOX_HOUSE="${BOX_HOUSE:-$ROOT/scenes/data/box_house.json}"
export GVLN_PEER_RESULTS="${GVLN_PEER_RESULTS:-$HERE/results}"
export PEER_RESULTS_DIR="$GVLN_PEER_RESULTS"

if [ ! -x "$VENV/bin/python3" ]; then
    python3 -m venv "$VENV"
fi
if ! "$VENV/bin/python3" -c "import pybullet, mujoco, numpy" 2>/dev/null; then
    "$VENV/bin/pip" install pybullet==3.2.7 mujoco==4.0.1 numpy
fi
PY="$VENV/bin/python3"
mkdir -p "$GVLN_PEER_RESULTS"
"$PY" "$HERE/bench_pybullet_physics.py" 2>&1 | grep -v "build time" | tee "$GVLN_PEER_RESULTS/pybullet_physics.log"
"$PY" "$HERE/bench_mujoco_physics.py" 2>&1 | tee "$GVLN_PEER_RESULTS/mujoco_physics.log"

if [ -z "${PEERS_ONLY:-}" ]; then
    cd "$ROOT"
    cargo bench --bench physics_step 2>&1 | tee "$GVLN_PEER_RESULTS/gvln_physics.log"
fi
