# One static library per module; thin programs in apps/.
function(robocut_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS" ${ARGN})
  add_library(robocut_${name} STATIC ${M_SOURCES})
  add_library(robocut::${name} ALIAS robocut_${name})
  target_include_directories(robocut_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
  target_link_libraries(robocut_${name} PUBLIC ${M_DEPS} PRIVATE $<BUILD_INTERFACE:robocut_flags>)
endfunction()

robocut_module(common
  SOURCES common/clock.cpp common/error.cpp common/fault.cpp common/phase.cpp common/config.cpp common/files.cpp
          ${PROJECT_BINARY_DIR}/generated/version.cpp
  DEPS Eigen3::Eigen tomlplusplus::tomlplusplus)
add_dependencies(robocut_common robocut_version)

robocut_module(rt
  SOURCES rt/rt_thread.cpp rt/cpu_latency.cpp
  DEPS robocut::common Threads::Threads)

robocut_module(log
  SOURCES log/session_log.cpp log/session_recorder.cpp
  DEPS robocut::common robocut::rt)

robocut_module(ft
  SOURCES ft/rdt.cpp ft/status.cpp ft/sequence.cpp ft/gravity.cpp ft/conditioner.cpp ft/netft_udp.cpp ft/netft_http.cpp
          ft/can.cpp ft/file_source.cpp ft/file_player.cpp ft/source_factory.cpp
  DEPS robocut::common robocut::rt robocut::log)
robocut_module(ft_calib SOURCES ft/gravity_calibration.cpp DEPS robocut::ft Ceres::ceres)

robocut_module(control
  SOURCES control/cutting_controller.cpp control/safety.cpp control/sequencer.cpp
          control/measurement.cpp control/control_step.cpp control/sensor_frame.cpp
  DEPS robocut::common robocut::ft)
target_compile_options(robocut_control PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)

robocut_module(learn
  SOURCES learn/metrics.cpp learn/mlp.cpp learn/ppo.cpp learn/model_file.cpp learn/agent.cpp learn/trainer.cpp
          learn/tuner.cpp
  DEPS robocut::common robocut::log robocut::rt robocut::control NLopt::nlopt)

robocut_module(ur
  SOURCES ur/rtde_codec.cpp ur/robot_state.cpp ur/rtde_client.cpp ur/dashboard_client.cpp
          ur/primary.cpp ur/primary_client.cpp ur/command_map.cpp
  DEPS robocut::common robocut::rt)

robocut_module(knife
  SOURCES knife/features.cpp knife/dataset.cpp knife/classifier.cpp knife/selection.cpp
  DEPS robocut::common robocut_libsvm)

robocut_module(sim
  SOURCES sim/food.cpp sim/cutting_model.cpp sim/arm.cpp sim/sensor.cpp sim/plant.cpp
          sim/lockstep.cpp sim/experiments.cpp sim/netft_server.cpp sim/rtde_server.cpp sim/sim_robot.cpp sim/dashboard_server.cpp sim/lockstep_cell.cpp sim/lockstep_io.cpp
          sim/program_model.cpp sim/cell_geometry.cpp sim/cell_knife_motion.cpp sim/served_cell.cpp
  DEPS robocut::common robocut::control robocut::ft robocut::log robocut::ur robocut::knife
       robocut::learn)
target_compile_definitions(robocut_sim PRIVATE ROBOCUT_FIRMWARE_DIR="${ROBOCUT_FIRMWARE_DIR}")
# The physics hot path (1 kHz step: arm, cutting model, sensor, plant, the simulated controller's
# cycle, the lockstep I/O, cell and runner) is one translation unit, so the per-step calls between
# them inline as link-time optimisation would make them, without LTO's link cost or its trouble
# with the sanitizer builds. It and the control library are compiled at -O3 outside Debug builds
# (docs/performance.md, "Simulator": 3-8 % per slice, bit-identical results).
set_target_properties(robocut_sim PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(sim/cutting_model.cpp sim/arm.cpp sim/sensor.cpp sim/plant.cpp
  sim/lockstep.cpp sim/sim_robot.cpp sim/lockstep_io.cpp sim/lockstep_cell.cpp
  TARGET_DIRECTORY robocut_sim PROPERTIES UNITY_GROUP physics)
# The plant never relies on errno from libm: let sqrt compile to one instruction.
target_compile_options(robocut_sim PRIVATE -fno-math-errno $<$<NOT:$<CONFIG:Debug>>:-O3>)

robocut_module(fit
  SOURCES fit/food_fit.cpp
  DEPS robocut::sim robocut::log Ceres::ceres)

robocut_module(eval
  SOURCES eval/knife_experiment.cpp eval/sweep.cpp eval/ppo_training.cpp eval/tuning.cpp
  DEPS robocut::knife robocut::sim robocut::learn)

robocut_module(replay
  SOURCES replay/replay.cpp replay/cell_metadata.cpp replay/ft_replay.cpp
  DEPS robocut::control robocut::log robocut::learn)

# robocutd's rooms (src/daemon/daemon_impl.hpp). No simulator: --sim starts robocut-sim serve.
robocut_module(daemon
  SOURCES daemon/api.cpp daemon/control_loop.cpp daemon/daemon.cpp daemon/live_io.cpp
          daemon/robot_link.cpp daemon/learner.cpp daemon/recordings.cpp daemon/tuned.cpp
          daemon/telemetry.cpp
          daemon/command_server.cpp daemon/sim_child.cpp daemon/requests.cpp daemon/jobs.cpp
          daemon/status.cpp daemon/policy.cpp
  DEPS robocut::control robocut::ft robocut::ur robocut::log robocut::knife robocut::replay
       robocut::learn
       nlohmann_json::nlohmann_json spdlog::spdlog PkgConfig::SYSTEMD)

# The human evaluation rig: F/T recording, AprilTag tracking, calibration, the same metrics.
robocut_module(human
  SOURCES human/tracking.cpp human/calibration.cpp human/session.cpp human/render.cpp
  DEPS robocut::ft robocut::log robocut::learn robocut_opencv PkgConfig::APRILTAG Ceres::ceres
       nlohmann_json::nlohmann_json)

add_subdirectory(apps)

# The protocol and driver libraries as a CMake package (docs/operations.md, "Using the drivers
# in your own code"): find_package(robocut) gives robocut::ur (RTDE, dashboard and primary
# clients, the RTDE codec), robocut::ft (Net F/T RDT, ATI CAN, recorded files, the conditioning)
# and what they need (robocut::common, robocut::rt, robocut::log).
include(CMakePackageConfigHelpers)
set(ROBOCUT_EXPORTED common rt log ft ur)
foreach(m IN LISTS ROBOCUT_EXPORTED)
  set_target_properties(robocut_${m} PROPERTIES EXPORT_NAME ${m})
  target_include_directories(robocut_${m} PUBLIC $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  list(APPEND ROBOCUT_EXPORTED_TARGETS robocut_${m})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/robocut/${m}
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/robocut COMPONENT dev)
endforeach()
install(TARGETS ${ROBOCUT_EXPORTED_TARGETS} EXPORT robocutTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
install(EXPORT robocutTargets NAMESPACE robocut::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/robocut COMPONENT dev)
file(WRITE ${PROJECT_BINARY_DIR}/robocutConfig.cmake
"# robocut's protocol and driver libraries: robocut::ur, robocut::ft (and robocut::common,
# robocut::rt, robocut::log, which they link).
include(CMakeFindDependencyMacro)
find_dependency(Eigen3 3.4 NO_MODULE)
find_dependency(tomlplusplus)
find_dependency(Threads)
include(\"\${CMAKE_CURRENT_LIST_DIR}/robocutTargets.cmake\")
")
write_basic_package_version_file(${PROJECT_BINARY_DIR}/robocutConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/robocutConfig.cmake ${PROJECT_BINARY_DIR}/robocutConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/robocut COMPONENT dev)
