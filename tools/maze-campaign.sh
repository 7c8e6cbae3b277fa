#!/usr/bin/env bash
# Issue 46's maze campaign with the remedy, in the order that reaches its "done when" first:
#   1. the other layouts' Large-UMaze and Medium-Maze (8 jobs of 5 seeds, about an hour each
#      on a 2-core host, two at a time);
#   2. (256, 256): td3 and dexr at beta 10000 (10 runs of about 50 minutes);
#   3. td3 on Large-Maze under TD3's own update (A.2.1's claim under the paper's update; one
#      job of about 25 minutes), then the rest of the layouts (Large-Maze: dexr, exp, derl);
#   4. the rest of (256, 256) (dexr at beta 1, 5 runs).
# Resumable: a run finished and kept in docs/results/data is not run again, and a run with a
# checkpoint in its root continues from it. Run it from a worktree of main of its own (moving
# files in the checkout must not break it), with the checkout's venv:
#   git worktree add --detach ../campaign main
#   cd ../campaign && PY=../main/.venv/bin/python nohup setsid tools/maze-campaign.sh \
#     >> ../runs/campaign.log 2>&1 &
# Stop it with Ctrl-C, or `kill -INT -- -<its process group>`: the jobs keep their checkpoints
# and the script stops (the same command resumes). Never run two of it on one OUT.
# After each job, copy its kept cell (docs/results/data/<grid>/<task>/<cell>) into main and
# commit it: a run that is not in main is run again on a fresh machine.
set -u
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${OUT:-../runs}
mkdir -p "$OUT"
exec 9>"$OUT/.maze-campaign.lock"
if ! flock -n 9; then echo "error: a maze-campaign.sh already runs on $OUT" >&2; exit 1; fi
part() {
  local grid=$1; shift
  echo "=== $(date -u +%FT%TZ) $grid --only $*"
  "$PY" -m dexr_ros.experiments run "config/experiments/$grid.yaml" --out "$OUT/$grid" \
    --workers 2 --no-figures --only "$@"
  # Stopped by Ctrl-C (its jobs kept their checkpoints): the next part must not start.
  local rc=$?
  if [ "$rc" -eq 130 ]; then exit 130; fi
}
part maze-remedy-layouts-150k 'PointMaze-LargeUMaze/*' 'PointMaze-MediumMaze/*'
part maze-remedy-256 '*/td3*' '*/dexr-disagreement-b10000*'
part maze-largemaze-td3 '*'
part maze-remedy-layouts-150k '*'
part maze-remedy-256 '*'
