# tests/integration/sweep: tools/sweep/sweep.py, the runner of experiment sweeps
# (tools/sweep/README.md). sweep_cli_test: its error paths and resume rules with a fake trainer
# and a fake sbatch (seconds, default labels). slurm_sweep_test: the point-mass smoke sweep on a
# real one-node Slurm cluster (munged, slurmctld, slurmd started as root by the test), one task
# requeued mid-run, another's trainer killed and its run resubmitted, the results byte for byte
# against the local backend's.
add_test(NAME sweep_cli_test
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/sweep_cli_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(sweep_cli_test PROPERTIES LABELS "unit;tools" TIMEOUT 120)
if(TARGET dodont_train)
  add_test(NAME slurm_sweep_test
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep_test.sh ${PROJECT_SOURCE_DIR}
                   ${PROJECT_BINARY_DIR}/bin ${CMAKE_CURRENT_BINARY_DIR}/slurm_sweep)
  # Skipped (77) only off CI, without root or the Slurm packages; PROCESSORS: the cluster's node
  # has every core. About a minute; the timeout is the sum of the script's own bounded waits, so
  # the script, not ctest, ends a hung run (and stops its daemons).
  set_tests_properties(slurm_sweep_test PROPERTIES LABELS integration TIMEOUT 900 PROCESSORS 2
                       SKIP_RETURN_CODE 77)
endif()
