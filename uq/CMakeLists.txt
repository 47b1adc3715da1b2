# uq/: studies, in folders by job (each with its README): study/ the study file, run/ the
# Monte Carlo over threads and ranks, stats/ the statistics, store/ the HDF5 results, report/
# the tables. The only place field and dem meet. HDF5 headers are confined to
# store/results_store.cpp and store/results_layout.cpp, MPI to run/transport_mpi.cpp.
add_library(uq
  study/study.cpp
  study/keys.cpp
  study/checks.cpp
  study/cells.cpp
  study/schema.cpp
  study/paths.cpp
  run/runner.cpp
  run/sequential.cpp
  run/realization.cpp
  run/codec.cpp
  run/scene.cpp
  run/console.cpp
  run/transport_mpi.cpp
  stats/weibull.cpp
  stats/size_effect.cpp
  stats/control_variate.cpp
  report/summary.cpp
  store/record.cpp
  store/results_store.cpp
  store/results_layout.cpp
  store/file_checks.cpp
  store/metrics.cpp
  run/field_export.cpp
  report/report_format.cpp
  report/tables.cpp
  report/multi_fidelity.cpp
)
target_include_directories(uq PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(uq SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(uq PUBLIC dem field fmt::fmt PRIVATE tomlplusplus::tomlplusplus ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES} MPI::MPI_CXX)
