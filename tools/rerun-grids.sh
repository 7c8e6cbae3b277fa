#!/usr/bin/env bash
# Issue 25's re-runs (resumable: run it again to continue where they stopped). Two lanes, one
# per core, from a separate worktree of main so that moving files in the checkout cannot break
# them, with the checkout's venv (the worktree has none; python -m imports the worktree's code):
#   git worktree add ../runs-tree main && PY=../main/.venv/bin/python ../runs-tree/tools/rerun-grids.sh
# Where they stand:  .venv/bin/python -m dexr_ros.experiments status <grid> --out <root>
set -u
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
lane() {
  for spec in "$@"; do
    grid=${spec%%:*}; root=${spec##*:}
    echo "=== $(date -u +%FT%TZ) $grid -> $root"
    "$PY" -m dexr_ros.experiments run "config/experiments/$grid.yaml" --workers 1 --out "$root"
  done
}
mkdir -p logs
# Every re-run of issue 25 is in docs/results/data (2026-12-17): the DEXR cells of
# evidence-beta, -beta-cheetah and -beta-100k, and the two lanes below (run again to repeat
# them): Walker2d at 100k and the bf16 check (issue 31's learning comparison, both tasks).
lane evidence-walker:runs/evidence-walker > logs/rerun-laneA.log 2>&1 &
lane bf16-check:runs/rerun/bf16-check > logs/rerun-laneB.log 2>&1 &
wait
