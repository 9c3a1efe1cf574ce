function(robocut_app name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_DEPS} robocut_flags)
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

robocut_app(robocutd SOURCES robocutd_main.cpp
  DEPS robocut::daemon CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(robocutd PRIVATE ROBOCUT_FIRMWARE_DIR="${ROBOCUT_FIRMWARE_DIR}"
  ROBOCUT_SYSCONF_DIR="${ROBOCUT_SYSCONF_DIR}")
robocut_app(robocut-jitter SOURCES jitter_main.cpp
  DEPS robocut::common robocut::rt CLI11::CLI11 nlohmann_json::nlohmann_json)
robocut_app(robocut-sim SOURCES sim_main.cpp sim_fit.cpp sim_sweep.cpp
  DEPS robocut::sim robocut::knife robocut::eval robocut::fit CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(robocut-sim PRIVATE ROBOCUT_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools"
  ROBOCUT_INSTALLED_TOOLS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/robocut/tools")
# robocutd --sim starts robocut-sim serve: build it with the daemon.
add_dependencies(robocutd robocut-sim)
robocut_app(robocut-learn SOURCES learn_main.cpp
  DEPS robocut::eval CLI11::CLI11 nlohmann_json::nlohmann_json)
robocut_app(robocut-knife SOURCES knife_main.cpp
  DEPS robocut::eval CLI11::CLI11 nlohmann_json::nlohmann_json)
robocut_app(robocut-ft-calib SOURCES ft_calib_main.cpp ft_calib_record.cpp
  DEPS robocut::ft_calib robocut::control robocut::ur CLI11::CLI11 nlohmann_json::nlohmann_json)
robocut_app(robocutctl SOURCES robocutctl_main.cpp
  DEPS robocut::common CLI11::CLI11 nlohmann_json::nlohmann_json)
robocut_app(robocut-replay SOURCES replay_main.cpp
  DEPS robocut::replay robocut::learn CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(robocut-replay PRIVATE ROBOCUT_FIRMWARE_DIR="${ROBOCUT_FIRMWARE_DIR}")
robocut_app(robocut-eval SOURCES eval_main.cpp eval_report.cpp
  DEPS robocut::eval CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(robocut-eval PRIVATE ROBOCUT_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools"
  ROBOCUT_INSTALLED_TOOLS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/robocut/tools")
robocut_app(robocut-human SOURCES human_main.cpp
  DEPS robocut::human robocut::sim CLI11::CLI11 nlohmann_json::nlohmann_json)
