#!/usr/bin/env bash
# A batch job for a Slurm cluster: one study over several nodes, one results file.
#   sbatch scripts/slurm_example.sh studies/cov_sweep.toml
# rftdem spreads realizations round-robin over the MPI ranks (one worker thread per rank by
# default under MPI); rank 0 writes every record to the results file as it arrives, so the
# file is on the file system rank 0 sees, and a job killed by its time limit resumes when
# resubmitted (finished realizations are kept). The records are bit-identical for any
# number of ranks.
#SBATCH --job-name=rftdem
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --output=rftdem-%j.log
set -euo pipefail
STUDY="${1:?usage: sbatch scripts/slurm_example.sh STUDY.toml}"
cd "${SLURM_SUBMIT_DIR:-.}"
# The packing is built once and cached; build it before the ranks start so that they all
# load it instead of racing to build it (rank 0 builds first in any case).
build/app/rftdem -q check "$STUDY" > /dev/null
build/app/rftdem -q field "$STUDY" --no-vtk -o "/tmp/rftdem-warm-$SLURM_JOB_ID.h5" > /dev/null
srun --mpi=pmix build/app/rftdem run "$STUDY"
# Then, anywhere: build/app/rftdem report <the study's results file (study.output)>.
