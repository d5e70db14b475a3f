include(Catch)

# Catch2's main is compiled once for every test executable (it is the slowest file to build,
# the more so under the sanitizers).
add_library(adfield_catch_main OBJECT main.cpp)
target_link_libraries(adfield_catch_main PRIVATE Catch2::Catch2 adfield::options)

# One executable per module, mirroring lib/; tags per module, [slow] on anything over a second.
function(adfield_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} $<TARGET_OBJECTS:adfield_catch_main> ${T_SOURCES})
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${T_LIBS})
  target_compile_definitions(${name} PRIVATE ADFIELD_BIN_DIR="$<TARGET_FILE_DIR:adfield-gen>"
                                               ADFIELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  catch_discover_tests(${name} TEST_SPEC "~[slow]" PROPERTIES LABELS ${name})
endfunction()

adfield_test(test_field SOURCES field/test_solver.cpp field/test_initial.cpp field/test_config.cpp
             LIBS adfield::field)
adfield_test(test_sensing SOURCES sensing/test_formation.cpp LIBS adfield::sensing)
adfield_test(test_estimation SOURCES estimation/test_kalman.cpp estimation/test_rls.cpp estimation/test_estimators.cpp
             LIBS adfield::estimation)
adfield_test(test_planning SOURCES planning/test_planning.cpp LIBS adfield::planning)
adfield_test(test_recon SOURCES recon/test_reconstruction.cpp recon/test_smoother.cpp recon/test_propagator.cpp recon/test_smoother_parts.cpp recon/test_marginal.cpp recon/test_axis_kernel.cpp
             recon/test_smoother_evidence.cpp recon/test_smoother_search.cpp
             LIBS adfield::recon)
adfield_test(test_episode SOURCES episode/test_identification.cpp episode/test_episode.cpp episode/test_marginal_gate.cpp
             episode/test_comparison.cpp episode/test_eval_report.cpp episode/test_map_scores.cpp LIBS adfield::episode)
adfield_test(test_rl SOURCES rl/test_env.cpp LIBS adfield::rl)
if(ADFIELD_WITH_TORCH)
  adfield_test(test_dqn SOURCES dqn/test_trainer.cpp dqn/test_learner.cpp LIBS adfield::dqn ${TORCH_LIBRARIES})
  # test_learner.cpp checks the learner against autograd, so it includes torch (system headers).
  target_include_directories(test_dqn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
endif()
adfield_test(test_io SOURCES io/test_h5.cpp LIBS adfield::io)
adfield_test(test_cli SOURCES cli/test_errors.cpp cli/test_heap.cpp cli/test_dqn_options.cpp
             LIBS adfield::episode_cli adfield::cli adfield::cli_dqn)
adfield_test(test_tools SOURCES tools/test_adfield_gen.cpp tools/test_episode_tools.cpp tools/test_episode_sd.cpp tools/test_episode_dqn.cpp
             tools/test_bad_inputs.cpp tools/run.cpp
             LIBS adfield::episode adfield::rl)
add_dependencies(test_tools adfield-gen episode-run recon-eval)
adfield_test(test_hifi_tools SOURCES tools/test_hifi_tools.cpp tools/test_replay.cpp tools/run.cpp LIBS adfield::hifi)
add_dependencies(test_hifi_tools adfield-gen episode-run recon-eval diffdrive-sim icp-localize)
if(ADFIELD_WITH_TORCH)
  adfield_test(test_tools_dqn SOURCES tools/test_dqn_train.cpp tools/run.cpp LIBS adfield::rl)
  add_dependencies(test_tools_dqn dqn-train episode-run adfield-gen)
endif()
adfield_test(test_robots SOURCES robots/test_robots.cpp robots/test_icp.cpp robots/test_wall_grid.cpp LIBS adfield::localization)
# The field suites reproduce from their seeds and every field generates (scripts/field-suite.py;
# not under the sanitizers: 40 fields of adfield-gen, and no code of ours but the generator's).
if(NOT ADFIELD_SANITIZE)
  add_test(NAME field_suites_reproduce COMMAND bash ${PROJECT_SOURCE_DIR}/tests/suite/check.sh
                                               $<TARGET_FILE_DIR:adfield-gen>)
  set_tests_properties(field_suites_reproduce PROPERTIES TIMEOUT 300)
  # make suite's summary over fields, on a table made up with answers known by hand.
  add_test(NAME suite_summary COMMAND bash ${PROJECT_SOURCE_DIR}/tests/suite/summary.sh)
  # scripts/compare-sweeps.py, the quality rule a speed change must keep, on made-up tables.
  add_test(NAME compare_sweeps COMMAND bash ${PROJECT_SOURCE_DIR}/tests/regress/compare_sweeps.sh)
  # The Slurm engine's report when sacct lags behind the controller (a made-up sacct, no cluster).
  add_test(NAME slurm_report_lag COMMAND bash ${PROJECT_SOURCE_DIR}/tests/slurm/report_lag.sh)
endif()
# The regression gate fails on a deliberate break (identification off) and passes without it.
# Not under the sanitizers: its references are those of the optimised build.
if(NOT ADFIELD_SANITIZE)
  add_test(NAME regress_gate_catches_a_break
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/regress/break.sh $<TARGET_FILE_DIR:episode-run>)
  set_tests_properties(regress_gate_catches_a_break PROPERTIES LABELS regress TIMEOUT 600)
endif()
