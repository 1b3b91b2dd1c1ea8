# Campaign bookkeeping (task list, per-run layout, merging, bootstrap intervals, reports, the
# sbatch script): engine-independent, so the local and Slurm engines share every byte it writes.
aeroasis_module(campaign
  PUBLIC_DEPS aeroasis::core
  PRIVATE_DEPS aeroasis::report fmt::fmt nlohmann_json::nlohmann_json)
