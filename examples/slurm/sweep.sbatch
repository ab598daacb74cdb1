#!/bin/bash
# One task of a sweep's Slurm array: the task's shard of the grid into the shared output
# directory. Submit the whole array (docs/cluster.md):
#
#   sbatch --array=0-15 --export=ALL,SWEEP_GRID=$PWD/grid.json,SWEEP_OUT=/shared/sweep-1 \
#       examples/slurm/sweep.sbatch
#
# The task reads its shard from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT, and its
# threads from SLURM_CPUS_PER_TASK. Resubmitting the same array resumes: finished runs
# are skipped, a killed task's unfinished runs are redone. Then merge once:
#
#   roadmap-monitor sweep merge /shared/sweep-1 --db sweep.db --logs logs/
#
#SBATCH --job-name=roadmap-sweep
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
set -euo pipefail
: "${SWEEP_GRID:?set SWEEP_GRID to the grid file (JSON, docs/cluster.md)}"
: "${SWEEP_OUT:?set SWEEP_OUT to the output directory on the shared filesystem}"
: "${SLURM_ARRAY_TASK_ID:?submit this script as an array job (sbatch --array=0-N)}"
exec "${ROADMAP_MONITOR:-roadmap-monitor}" sweep run --grid "$SWEEP_GRID" --out "$SWEEP_OUT"
