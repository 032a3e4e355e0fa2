"""Campaign tables on Slurm: slurm (`/usr/bin/python3 -m studies.cluster.slurm submit|status`,
docs/cluster.md) and slurm_estimate (wall time and memory of a row from measured throughput)."""
