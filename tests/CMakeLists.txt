find_package(GTest REQUIRED)
include(GoogleTest)

# robocut_test(NAME SOURCES ... DEPS ... [LABELS ...]): one gtest binary, tests discovered.
function(robocut_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} GTest::gtest GTest::gtest_main GTest::gmock
    robocut_flags)
  target_compile_definitions(${name} PRIVATE
    ROBOCUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ROBOCUT_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

robocut_test(common_test
  SOURCES common/config_test.cpp common/fault_test.cpp common/clock_test.cpp common/random_test.cpp
          common/files_test.cpp
  DEPS robocut::common)

robocut_test(rt_test
  SOURCES rt/spsc_ring_test.cpp rt/latest_slot_test.cpp rt/periodic_timer_test.cpp rt/phase_lock_test.cpp
          rt/rt_thread_test.cpp
  DEPS robocut::rt)

robocut_test(log_test
  SOURCES log/session_log_test.cpp log/session_recorder_test.cpp
  DEPS robocut::log)

robocut_test(human_test SOURCES human/human_test.cpp DEPS robocut::human robocut::sim)

robocut_test(learn_test SOURCES learn/metrics_test.cpp learn/ppo_test.cpp learn/tuner_test.cpp
  DEPS robocut::learn)

# Real-time allocation checks: the RTSan runtime from libclang-rt-19-dev, linked whole into the
# test binary (g++ has no -fsanitize=realtime; we bracket RT sections with __rtsan_realtime_enter
# and __rtsan_realtime_exit). Not combinable with ASan/TSan builds.
set(ROBOCUT_RTSAN_LIB /usr/lib/llvm-19/lib/clang/19/lib/linux/libclang_rt.rtsan-x86_64.a)
if(ROBOCUT_RTSAN_TESTS AND NOT ROBOCUT_SANITIZE)
  if(NOT EXISTS ${ROBOCUT_RTSAN_LIB})
    message(FATAL_ERROR "RTSan runtime not found at ${ROBOCUT_RTSAN_LIB}: run tools/setup-deps.sh "
                        "(libclang-rt-19-dev) or configure with -DROBOCUT_RTSAN_TESTS=OFF")
  endif()
  set(ROBOCUT_HAVE_RTSAN ON PARENT_SCOPE)
  set(ROBOCUT_HAVE_RTSAN ON)
  function(robocut_rtsan_test name)
    cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
    robocut_test(${name} SOURCES ${T_SOURCES} DEPS ${T_DEPS} LABELS "unit;rtsan")
    target_link_options(${name} PRIVATE -Wl,--whole-archive ${ROBOCUT_RTSAN_LIB}
      -Wl,--no-whole-archive)
    target_link_libraries(${name} PRIVATE dl rt)
  endfunction()
  robocut_rtsan_test(rt_alloc_test SOURCES rt/rt_alloc_test.cpp DEPS robocut::rt robocut::log)
  robocut_rtsan_test(control_alloc_test SOURCES control/control_alloc_test.cpp
    DEPS robocut::sim robocut::knife robocut::eval)
  robocut_rtsan_test(control_loop_alloc_test SOURCES daemon/control_loop_alloc_test.cpp
    DEPS robocut::daemon robocut::sim)
endif()

# Program-level checks of robocutd --check-config.
add_test(NAME robocutd_check_config_accepts_shipped_file
  COMMAND robocutd --check-config ${PROJECT_SOURCE_DIR}/firmware_cfg/robocut.toml)
set_tests_properties(robocutd_check_config_accepts_shipped_file PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "target_force_min_n = -30")
add_test(NAME robocutd_check_config_rejects_bad_file
  COMMAND robocutd --check-config ${PROJECT_SOURCE_DIR}/tests/data/bad_config.toml)
set_tests_properties(robocutd_check_config_rejects_bad_file PROPERTIES LABELS unit WILL_FAIL TRUE)
add_test(NAME robocutd_check_config_names_line_and_key
  COMMAND robocutd --check-config ${PROJECT_SOURCE_DIR}/tests/data/bad_config.toml)
set_tests_properties(robocutd_check_config_names_line_and_key PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "bad_config.toml:4: control.target_force_min_n = -45: must be in \\[-30, 0\\]")

add_test(NAME robocutd_check_config_refuses_what_it_cannot_use
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_config.sh
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/robocutd ${PROJECT_SOURCE_DIR}/firmware_cfg/robocut.toml
          ${CMAKE_CURRENT_BINARY_DIR}/check_config)
set_tests_properties(robocutd_check_config_refuses_what_it_cannot_use PROPERTIES LABELS unit)

if(ROBOCUT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

robocut_test(control_test SOURCES control/cutting_controller_test.cpp control/safety_test.cpp
  control/butterworth_test.cpp control/measurement_test.cpp
  DEPS robocut::control)

robocut_test(sim_test
  SOURCES sim/cutting_model_test.cpp sim/library_test.cpp sim/plant_test.cpp
          sim/program_model_test.cpp sim/sim_robot_test.cpp sim/stream_timeline_test.cpp
  DEPS robocut::sim)
robocut_test(sim_behaviour_test SOURCES sim/behaviour_test.cpp DEPS robocut::sim)
robocut_test(fit_test SOURCES sim/fit_test.cpp DEPS robocut::fit robocut::sim)
robocut_test(knife_test SOURCES knife/knife_test.cpp DEPS robocut::knife)
robocut_test(knife_experiment_test SOURCES eval/knife_experiment_test.cpp DEPS robocut::eval)
robocut_test(sweep_test SOURCES eval/sweep_test.cpp DEPS robocut::eval)
robocut_test(ppo_training_test SOURCES eval/ppo_training_test.cpp DEPS robocut::eval robocut::replay)
robocut_test(tuning_test SOURCES eval/tuning_test.cpp DEPS robocut::eval)
robocut_test(ft_protocol_test SOURCES ft/rdt_test.cpp ft/can_test.cpp ft/netft_http_test.cpp
  ft/rate_window_test.cpp
  DEPS robocut::ft)
robocut_test(ft_loopback_test SOURCES ft/netft_loopback_test.cpp ft/netft_http_loopback_test.cpp DEPS robocut::ft robocut::sim
  LABELS integration)
robocut_test(ft_replay_calib_test SOURCES ft/file_gravity_test.cpp DEPS robocut::ft_calib robocut::sim)
robocut_test(ft_file_player_test SOURCES ft/file_player_test.cpp DEPS robocut::ft
  LABELS integration)
add_dependencies(ft_replay_calib_test robocut-ft-calib)
robocut_test(sim_serve_test SOURCES ft/sim_serve_test.cpp DEPS robocut::ft nlohmann_json::nlohmann_json
  LABELS integration)

if(ROBOCUT_HARDWARE_TESTS)
  # Needs a kernel with SocketCAN and a vcan0 interface: modprobe vcan; ip link add dev vcan0 type vcan; ip link set vcan0 up
  robocut_test(ft_vcan_test SOURCES ft/vcan_test.cpp DEPS robocut::ft LABELS hardware)
endif()
robocut_test(ur_codec_test SOURCES ur/rtde_codec_test.cpp ur/primary_test.cpp
  ur/command_map_test.cpp DEPS robocut::ur)
robocut_test(ur_loopback_test SOURCES ur/rtde_loopback_test.cpp DEPS robocut::ur robocut::sim
  LABELS integration)

if(ROBOCUT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ROBOCUT_FUZZ needs clang (configure with CXX=clang++-19; tools/fuzz.sh does it)")
  endif()
  # One libFuzzer target per parser of outside bytes (tools/fuzz.sh; docs/security.md).
  function(robocut_fuzz name)
    add_executable(${name} fuzz/${name}.cpp)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE ${ARGN})
    list(APPEND ROBOCUT_FUZZ_TARGETS ${name})
    set(ROBOCUT_FUZZ_TARGETS ${ROBOCUT_FUZZ_TARGETS} PARENT_SCOPE)
  endfunction()
  robocut_fuzz(rtde_codec_fuzz robocut::ur)
  robocut_fuzz(rtde_server_fuzz robocut::sim)
  robocut_fuzz(api_request_fuzz robocut::daemon nlohmann_json::nlohmann_json)
  robocut_fuzz(netft_rdt_fuzz robocut::ft)
  robocut_fuzz(ati_can_fuzz robocut::ft)
  robocut_fuzz(config_fuzz robocut::common)
  robocut_fuzz(session_log_fuzz robocut::log)
  robocut_fuzz(recorded_csv_fuzz robocut::ft robocut::replay)
  robocut_fuzz(knife_model_fuzz robocut::knife)
  robocut_fuzz(ppo_model_fuzz robocut::learn)
  add_custom_target(fuzz_targets DEPENDS ${ROBOCUT_FUZZ_TARGETS})
endif()
robocut_test(ur_script_test SOURCES ur/script_test.cpp DEPS robocut::ur)
robocut_test(ur_dashboard_test SOURCES ur/dashboard_test.cpp DEPS robocut::ur robocut::sim
  LABELS integration)
robocut_test(sequencer_test SOURCES control/sequencer_test.cpp control/sensor_frame_test.cpp
  DEPS robocut::sim robocut::knife)

# robocut-sim session: the SVM picks the serrated knife for potato and cuts three slices.
add_test(NAME robocut_sim_session_selects_the_serrated_knife_for_potato
  COMMAND robocut-sim session --food potato --slices 3)
set_tests_properties(robocut_sim_session_selects_the_serrated_knife_for_potato PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "serrated knife \\(library: serrated\\).*\\| 3 \\| cut \\|")
add_test(NAME robocut_sim_session_keeps_the_fruit_knife_for_cucumber
  COMMAND robocut-sim session --food cucumber --slices 2)
set_tests_properties(robocut_sim_session_keeps_the_fruit_knife_for_cucumber PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "fruit knife \\(library: fruit\\).*\\| 2 \\| cut \\|")
# Soft food: the approach must feel tofu (about 1 N) before the board.
add_test(NAME robocut_sim_session_finds_and_cuts_soft_tofu
  COMMAND robocut-sim session --food tofu --slices 2)
set_tests_properties(robocut_sim_session_finds_and_cuts_soft_tofu PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "fruit knife \\(library: fruit\\).*\\| 2 \\| cut \\|")
add_test(NAME robocut_sim_session_rejects_an_unknown_food COMMAND robocut-sim session --food durian)
set_tests_properties(robocut_sim_session_rejects_an_unknown_food PROPERTIES LABELS unit WILL_FAIL TRUE)

# robocut-sim fit on a recorded robocutd session (its metadata: board height, edge offsets).
add_test(NAME robocut_sim_fit_fits_a_recorded_session_and_writes_a_food_entry
  COMMAND robocut-sim fit --food tofu --log ${PROJECT_SOURCE_DIR}/tests/data/sessions/tofu_fruit_saw.csv
          --free r_j_m2,mu --out ${CMAKE_CURRENT_BINARY_DIR}/tofu_fit.toml --json)
set_tests_properties(robocut_sim_fit_fits_a_recorded_session_and_writes_a_food_entry PROPERTIES
  LABELS unit PASS_REGULAR_EXPRESSION "\"converged\": true.*\"slices\": 2")
add_test(NAME robocut_sim_fit_names_an_unknown_parameter
  COMMAND sh -c "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/robocut-sim fit --food tofu --log ${PROJECT_SOURCE_DIR}/tests/data/sessions/tofu_fruit_saw.csv --free colour --out ${CMAKE_CURRENT_BINARY_DIR}/never.toml; echo exit=$?; test -e ${CMAKE_CURRENT_BINARY_DIR}/never.toml && echo WROTE")
set_tests_properties(robocut_sim_fit_names_an_unknown_parameter PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "cannot fit 'colour'.*exit=64" FAIL_REGULAR_EXPRESSION "WROTE")

# A log that cannot be written (disk full: /dev/full) fails the command instead of passing silently.
add_test(NAME robocut_sim_cut_fails_when_the_log_cannot_be_written
  COMMAND robocut-sim cut --food potato --knife fruit --fz -15 --vs 1 --log /dev/full)
set_tests_properties(robocut_sim_cut_fails_when_the_log_cannot_be_written PROPERTIES LABELS unit WILL_FAIL TRUE)

# robocut-learn pretrain: the documented commands (docs/learning.md) write the shipped models byte
# for byte. Label `reproduce`, not `unit`: the sanitizer builds compile differently (Debug), and
# the bytes are those of the release build the models were trained with.
foreach(m "cucumber fruit ppo_fruit_cucumber" "baguette serrated ppo_serrated_baguette")
  separate_arguments(m)
  list(GET m 0 food)
  list(GET m 1 knife)
  list(GET m 2 file)
  add_test(NAME robocut_learn_pretrain_reproduces_the_shipped_${knife}_knife_model
    COMMAND sh -c "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/robocut-learn pretrain --food ${food} --knife ${knife} --slim --candidates 20 --out ${CMAKE_CURRENT_BINARY_DIR}/pretrain_${food}.model && cmp ${CMAKE_CURRENT_BINARY_DIR}/pretrain_${food}.model ${PROJECT_SOURCE_DIR}/firmware_cfg/models/${file}.model && echo REPRODUCED")
  set_tests_properties(robocut_learn_pretrain_reproduces_the_shipped_${knife}_knife_model
    PROPERTIES LABELS reproduce PASS_REGULAR_EXPRESSION "chosen: seed [0-9]+.*REPRODUCED")
endforeach()
# No candidate ends converged (3 slices are too few): exit 1, the reason, nothing written.
add_test(NAME robocut_learn_pretrain_writes_nothing_when_no_candidate_converges
  COMMAND sh -c "rm -f ${CMAKE_CURRENT_BINARY_DIR}/never.model; ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/robocut-learn pretrain --food cucumber --slices 3 --candidates 2 --out ${CMAKE_CURRENT_BINARY_DIR}/never.model; echo exit=$?; test -e ${CMAKE_CURRENT_BINARY_DIR}/never.model && echo WROTE")
set_tests_properties(robocut_learn_pretrain_writes_nothing_when_no_candidate_converges PROPERTIES
  LABELS unit PASS_REGULAR_EXPRESSION "none of seeds 1-2 ends its 3 slices converged.*not written.*exit=1"
  FAIL_REGULAR_EXPRESSION "WROTE")

robocut_test(daemon_test SOURCES daemon/control_loop_test.cpp daemon/api_test.cpp
  DEPS robocut::daemon robocut::sim)
robocut_test(replay_test SOURCES replay/replay_test.cpp DEPS robocut::replay robocut::sim)
robocut_test(daemon_integration_test SOURCES daemon/daemon_integration_test.cpp
  daemon/restart_test.cpp daemon/robot_side_test.cpp daemon/hardening_test.cpp
  daemon/io_identity_test.cpp daemon/sensor_chain_test.cpp daemon/ctl_permission_test.cpp
  daemon/policy_daemon_test.cpp
  DEPS robocut::daemon robocut::sim robocut::learn LABELS integration)
add_dependencies(daemon_integration_test robocutd robocutctl robocut-sim robocut-ft-calib)

# robocut-eval paper: files, methods, the human column, refusals (tests/apps/check_eval.sh).
add_test(NAME robocut_eval_paper_writes_the_table_and_refuses_bad_input
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_eval.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
          ${CMAKE_CURRENT_BINARY_DIR}/eval_check)
set_tests_properties(robocut_eval_paper_writes_the_table_and_refuses_bad_input PROPERTIES
  LABELS unit PASS_REGULAR_EXPRESSION "robocut-eval checks passed")

# tools/ppo-study.sh, the learner's convergence study of docs/learning.md, on a small grid: every
# run, both tables and the convergence counts (2 foods x 2 seeds: 4 runs each).
add_test(NAME ppo_study_runs_the_convergence_study_and_prints_its_tables
  COMMAND bash ${PROJECT_SOURCE_DIR}/tools/ppo-study.sh --out ${CMAKE_CURRENT_BINARY_DIR}/ppo_study
          --foods tofu,potato --seeds 2 --scratch-slices 4 --fine-slices 3 --sweep-seeds 1 --jobs 2
          --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(ppo_study_runs_the_convergence_study_and_prints_its_tables PROPERTIES
  LABELS unit ENVIRONMENT "ROBOCUT_FIRMWARE_DIR=${PROJECT_SOURCE_DIR}/firmware_cfg"
  PASS_REGULAR_EXPRESSION "From scratch, 4 slices, seeds 1-2:.*[|] tofu [|].*[|] potato [|].*converged at slice 3 or earlier [(]stable from slice 1[)]: [0-4] of 4 runs.*Fine-tuned from the shipped pre-trained models, 3 slices.*[|] tofu [|].*[|] potato [|].*converged at slice 15 or earlier [(]stable from slice 13[)]: [0-4] of 4 runs.*Constant set-point sweeps, 1 samples per cell:.*[|] tofu [|] fruit [|].*[|] potato [|] serrated [|]")

# The offline tools' one exit-code table (src/apps/exit_codes.hpp, docs/operations.md).
add_test(NAME offline_tools_exit_with_the_documented_code_for_each_kind_of_failure
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_exit_codes.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
          ${PROJECT_SOURCE_DIR})
set_tests_properties(offline_tools_exit_with_the_documented_code_for_each_kind_of_failure
  PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "exit-code checks passed"
  ENVIRONMENT "ROBOCUT_FIRMWARE_DIR=${PROJECT_SOURCE_DIR}/firmware_cfg")

# robocutctl's global options before and after every subcommand.
# robocut-human: the four steps on the rendered example of tests/data/human, bad input.
add_test(NAME robocut_human_runs_the_four_steps_on_the_rendered_example
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_human.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
          ${PROJECT_SOURCE_DIR})
set_tests_properties(robocut_human_runs_the_four_steps_on_the_rendered_example PROPERTIES
  LABELS "unit" ENVIRONMENT "ROBOCUT_FIRMWARE_DIR=${PROJECT_SOURCE_DIR}/firmware_cfg")

# The figure-drawing apps find a python3 with matplotlib behind one on PATH that lacks it.
add_test(NAME robocut_sim_sweep_draws_with_the_python3_that_has_matplotlib
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_plot_python.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(robocut_sim_sweep_draws_with_the_python3_that_has_matplotlib PROPERTIES
  LABELS "unit" ENVIRONMENT "ROBOCUT_FIRMWARE_DIR=${PROJECT_SOURCE_DIR}/firmware_cfg")

add_test(NAME robocutctl_takes_global_options_before_and_after_every_subcommand
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_ctl_options.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(robocutctl_takes_global_options_before_and_after_every_subcommand PROPERTIES
  LABELS unit PASS_REGULAR_EXPRESSION "all accepted")

# find_package(robocut): a consumer project builds against the installed package (not in the
# sanitizer builds: their libraries need the sanitizer runtime the consumer does not link).
if(NOT ROBOCUT_SANITIZE)
  add_test(NAME find_package_robocut_builds_a_consumer_against_the_installed_drivers
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_package_consumer.sh ${PROJECT_BINARY_DIR}
            ${CMAKE_CURRENT_BINARY_DIR}/package_consumer)
  set_tests_properties(find_package_robocut_builds_a_consumer_against_the_installed_drivers
    PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "consumer ok.*package consumer checks passed")
endif()

# The systemd unit: systemd-analyze verify, the keys the daemon relies on.
add_test(NAME systemd_unit_verifies
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/verify_unit.sh
          ${PROJECT_SOURCE_DIR}/firmware_cfg/systemd/robocutd.service
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_CURRENT_BINARY_DIR}/unit_check)
set_tests_properties(systemd_unit_verifies PROPERTIES LABELS unit)
# The unit's SystemCallFilter= allows every system call robocutd makes (robocutd --sim under
# strace through start-up, home, a cut and shutdown).
add_test(NAME systemd_unit_allows_every_system_call_robocutd_makes
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_unit_syscalls.py
          ${PROJECT_SOURCE_DIR}/firmware_cfg/systemd/robocutd.service
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR}/firmware_cfg
          ${CMAKE_CURRENT_BINARY_DIR}/unit_syscalls)
set_tests_properties(systemd_unit_allows_every_system_call_robocutd_makes PROPERTIES
  LABELS integration PASS_REGULAR_EXPRESSION "every system call is allowed" TIMEOUT 600)

# cmake --install into a staging prefix: binaries, configuration, control program, unit.
add_test(NAME cmake_install_stages_everything
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_install.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/install_check)
set_tests_properties(cmake_install_stages_everything PROPERTIES LABELS unit)
add_test(NAME robocut_replay_reproduces_a_recorded_session
  COMMAND robocut-replay ${PROJECT_SOURCE_DIR}/tests/data/sessions/tofu_fruit_saw.csv --json)
set_tests_properties(robocut_replay_reproduces_a_recorded_session PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "\"diverged\": false")
# The recorded test session measured: R, CE and CR of every slice.
add_test(NAME robocut_replay_measures_the_reward_and_metrics_of_a_recorded_session
  COMMAND robocut-replay ${PROJECT_SOURCE_DIR}/tests/data/sessions/tofu_fruit_saw.csv --metrics --json)
set_tests_properties(robocut_replay_measures_the_reward_and_metrics_of_a_recorded_session PROPERTIES
  LABELS unit PASS_REGULAR_EXPRESSION "\"CR_cm_s\": [0-9.]+.*\"outcome\": \"cut\"")
# --ft: a recorded force stream with its motion; a session log has its own.
add_test(NAME robocut_replay_ft_cuts_a_session_log_into_its_slices
  COMMAND robocut-replay --ft ${PROJECT_SOURCE_DIR}/tests/data/sessions/tofu_fruit_saw.csv --json)
set_tests_properties(robocut_replay_ft_cuts_a_session_log_into_its_slices PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "\"cuts\": \\[.*\"CR_cm_s\".*\"CR_cm_s\".*\"touches\": [0-2]\n")
add_test(NAME robocut_replay_ft_without_a_file_is_a_usage_error
  COMMAND sh -c "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/robocut-replay; echo exit=$?")
set_tests_properties(robocut_replay_ft_without_a_file_is_a_usage_error PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "a session log or --ft FILE is required.*exit=64")
add_test(NAME robocut_replay_rejects_a_missing_log
  COMMAND robocut-replay ${PROJECT_SOURCE_DIR}/tests/data/sessions/no_such.csv)
set_tests_properties(robocut_replay_rejects_a_missing_log PROPERTIES LABELS unit WILL_FAIL TRUE)
# A header value that is not a number: exit 65 (a malformed file) with the key named, not an
# abort (exit 134).
add_test(NAME robocut_replay_names_a_bad_header_value
  COMMAND sh -c "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/robocut-replay ${PROJECT_SOURCE_DIR}/tests/data/bad_header_session.csv; echo exit=$?")
set_tests_properties(robocut_replay_names_a_bad_header_value PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "metadata slices = 'abc'.*exit=65")
