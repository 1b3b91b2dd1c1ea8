# A campaign: its bookkeeping (task list, per-run layout, merging, bootstrap intervals, reports,
# the sbatch script), engine-independent so the local and Slurm engines share every byte it
# writes; the engines; and the task, which flies one mission (mission/).
find_package(Threads REQUIRED)
aeroasis_module(campaign
  PUBLIC_DEPS aeroasis::core aeroasis::mission
  PRIVATE_DEPS aeroasis::report fmt::fmt nlohmann_json::nlohmann_json spdlog::spdlog
               Threads::Threads)
