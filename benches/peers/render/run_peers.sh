#!/bin/bash
# Peer render benchmark: pybullet's TinyRenderer and MuJoCo (OSMesa / llvmpipe) render the peer box
# house (/work/shared/peers/box_house.json) at the shared resolutions and in gvln's stitched case
# (3 x 320x256, HFOV 60 deg, yaw +60/0/-60 -> 960x256), writing results/*.json; then, unless
# PEERS_ONLY is set, `cargo bench --bench render` measures ours in the same run and prints ratios.
# Nothing else should be running. Not part of `cargo test`.
#
# The two Python scripts beside this file are adapted copies of /work/shared/peers/
# bench_pybullet_render.py and bench_mujoco_render.py (shared/ is read-only in CI); see their headers.
#
#   bash benches/peers/render/run_peers.sh               # venv + peers + our bench
#   PEERS_ONLY=1 bash benches/peers/render/run_peers.sh  # peers only
#   QUICK=1 ...                                          # RUNS=2, FRAMES=20 (smoke test)
#   RUNS=5 FRAMES=100 (pybullet) / FRAMES=300 (mujoco)   # the peer scripts' defaults
#   PITCH_DOWN_DEG=0                                     # pitch of the stitched case (default 0)
#   VENV=path  BOX_HOUSE=path  PEER_RESULTS_DIR=path
#
# Output: results/pybullet_render.json, results/mujoco_render.json (llvmpipe default threads) and
# results/mujoco_render_lp0.json (LP_NUM_THREADS=0, single-threaded), + .log and .npz samples
# (pybullet_stitched_gvln_pose0.npz: the stitched case at camera pose 0).
# JSON: {"tool", "version", "python", ..., "runs_per_case", "frames_per_run", "warmup_frames",
#        "results": [{"work", "res", "unit": "frames/s"|"obs/s", "min", "median", "max", "runs": [...],
#                     "case": "stitched_gvln" (+ "hfov_deg", "yaw_offsets_deg", "pitch_down_deg",
#                     MuJoCo: "offsamples") on the gvln stitched rows}]}
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
VENV="${VENV:-$HERE/../.venv-peers}"
export BOX_HOUSE="${BOX_HOUSE:-$ROOT/scenes/data/box_house.json}"
export PEER_RESULTS_DIR="${PEER_RESULTS_DIR:-$HERE/results}"
export PITCH_DOWN_DEG="${PITCH_DOWN_DEG:-0}"
if [ -n "${QUICK:-}" ]; then
    export RUNS="${RUNS:-2}" FRAMES="${FRAMES:-20}"
fi
if [ ! -f "$BOX_HOUSE" ]; then
    echo "box house not found at $BOX_HOUSE (set BOX_HOUSE)" >&2
    exit 1
fi

# MuJoCo renders headless through OSMesa.
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y libosmesa6
    else
        echo "libOSMesa is missing: run 'apt-get install -y libosmesa6' as root" >&2
        exit 1
    fi
fi

if [ ! -x "$VENV/bin/python3" ]; then
    python3 -m venv "$VENV"
    # keep the venv out of git wherever it lives
    echo '*' > "$VENV/.gitignore"
fi
if ! "$VENV/bin/python3" -c "import pybullet, mujoco, numpy" 2>/dev/null; then
    "$VENV/bin/pip" install pybullet==3.2.7 mujoco==4.0.1 numpy
fi
PY="$VENV/bin/python3"
mkdir -p "$PEER_RESULTS_DIR"
"$PY" "$HERE/bench_pybullet_render.py" 2>&1 | grep -v "build time" | tee "$PEER_RESULTS_DIR/pybullet_render.log"
MUJOCO_GL=osmesa "$PY" "$HERE/bench_mujoco_render.py" 2>&1 | tee "$PEER_RESULTS_DIR/mujoco_render.log"
# llvmpipe on the main thread only (LP_NUM_THREADS=0): the single-core comparison
MUJOCO_GL=osmesa LP_NUM_THREADS=0 BENCH_TAG=_lp0 "$PY" "$HERE/bench_mujoco_render.py" 2>&1 \
    | tee "$PEER_RESULTS_DIR/mujoco_render_lp0.log"

if [ -z "${PEERS_ONLY:-}" ]; then
    cd "$ROOT"
    cargo bench --bench render 2>&1 | tee "$PEER_RESULTS_DIR/gvln_render.log"
fi
