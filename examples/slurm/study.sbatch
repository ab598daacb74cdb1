#!/bin/bash
# One task of the paper's study as a Slurm array: the task's share of the seeds (all five
# methods and all ten pairs of each) into the shared parts directory (docs/cluster.md).
#
#   sbatch --array=0-9 --cpus-per-task=2 \
#       --export=ALL,STUDY_ARGS="--scene hook --runs 10",STUDY_PARTS=/shared/study-hook \
#       examples/slurm/study.sbatch
#   roadmap-monitor study --scene hook --runs 10 --parts /shared/study-hook --merge --out hook/
#
# The merge takes the same study options as the shards (a part of another study is refused).
#SBATCH --job-name=roadmap-study
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
set -euo pipefail
: "${STUDY_PARTS:?set STUDY_PARTS to the parts directory on the shared filesystem}"
: "${SLURM_ARRAY_TASK_ID:?submit this script as an array job (sbatch --array=0-N)}"
# shellcheck disable=SC2086 # STUDY_ARGS is a list of options
exec "${ROADMAP_MONITOR:-roadmap-monitor}" study ${STUDY_ARGS:-} --json --parts "$STUDY_PARTS"
