# The Debian packages, built by CPack (tools/package.sh; docs/operations.md, "Install"):
#   robocut      the programs, /etc/robocut (conffiles), the unit, sysusers, tmpfiles, sysctl and
#                udev entries, the shipped models, docs, man pages, the plotting scripts;
#   robocut-dev  headers, the static protocol and driver libraries, find_package(robocut).
# Only a tree configured with CMAKE_INSTALL_PREFIX=/usr and ROBOCUT_DEB=ON makes them: the
# configuration must land in /etc, and the man pages, changelog and copyright are built then.
option(ROBOCUT_DEB "Build the Debian package's extra files (man pages via help2man, changelog)" OFF)

set(ROBOCUT_MAN_PAGES
  "robocutd|8|real-time food-cutting controller daemon for a UR5e with a wrist F/T sensor"
  "robocutctl|1|command robocutd over its Unix socket"
  "robocut-sim|1|simulated UR5e, F/T sensor and food: lockstep experiments and the served cell"
  "robocut-replay|1|replay session logs and recorded F/T files through the control step"
  "robocut-knife|1|trial cuts, the knife-selection SVM and the knife experiments"
  "robocut-learn|1|PPO tunes the cutting set-points, in lockstep simulation"
  "robocut-eval|1|the paper's evaluation of the set-point policies, in lockstep simulation"
  "robocut-ft-calib|1|F/T sensor gravity and mounting calibration from static poses"
  "robocut-jitter|1|wake-up latency of a periodic SCHED_FIFO thread"
  "robocut-human|1|the human evaluation rig: handle F/T, AprilTag tracking, calibration, metrics")

if(ROBOCUT_DEB)
  if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
    message(FATAL_ERROR "ROBOCUT_DEB=ON needs -DCMAKE_INSTALL_PREFIX=/usr (it is "
      "${CMAKE_INSTALL_PREFIX}): the package's configuration goes to /etc/robocut")
  endif()
  find_program(ROBOCUT_HELP2MAN help2man)
  find_program(ROBOCUT_GZIP gzip REQUIRED)
  if(NOT ROBOCUT_HELP2MAN)
    message(FATAL_ERROR "ROBOCUT_DEB=ON makes the man pages with help2man, which is not "
      "installed: apt-get install help2man (tools/package.sh does)")
  endif()

  # Man pages from each program's --help.
  set(man_outputs)
  foreach(entry IN LISTS ROBOCUT_MAN_PAGES)
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 prog)
    list(GET parts 1 sec)
    list(GET parts 2 what)
    set(page ${PROJECT_BINARY_DIR}/man/${prog}.${sec})
    add_custom_command(OUTPUT ${page}.gz
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
      COMMAND ${ROBOCUT_HELP2MAN} --no-info --no-discard-stderr --section=${sec}
              --version-string=${PROJECT_VERSION} --source=robocut --name=${what}
              --output=${page} $<TARGET_FILE:${prog}>
      COMMAND ${ROBOCUT_GZIP} -9nf ${page}
      DEPENDS ${prog}
      COMMENT "man page ${prog}(${sec}) from --help"
      VERBATIM)
    list(APPEND man_outputs ${page}.gz)
    install(FILES ${page}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${sec} COMPONENT runtime)
  endforeach()
  add_custom_target(robocut_man_pages ALL DEPENDS ${man_outputs})

  # changelog.Debian.gz and copyright, as Debian policy wants them in each package's doc dir.
  # The date honours SOURCE_DATE_EPOCH (reproducible builds).
  string(TIMESTAMP deb_date "%a, %d %b %Y %H:%M:%S +0000" UTC)
  set(deb_dir ${PROJECT_BINARY_DIR}/package)
  foreach(pkg robocut robocut-dev)
    file(WRITE ${deb_dir}/${pkg}/changelog.Debian
"${pkg} (${PROJECT_VERSION}-1) unstable; urgency=medium

  * Built from the robocut source tree by tools/package.sh.

 -- The robocut authors <robocut@example.org>  ${deb_date}
")
    execute_process(COMMAND ${ROBOCUT_GZIP} -9nf ${deb_dir}/${pkg}/changelog.Debian
      COMMAND_ERROR_IS_FATAL ANY)
  endforeach()
  install(FILES ${deb_dir}/robocut/changelog.Debian.gz tools/package/copyright
    DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/robocut COMPONENT runtime)
  install(FILES ${deb_dir}/robocut-dev/changelog.Debian.gz tools/package/copyright
    DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/robocut-dev COMPONENT dev)
  install(FILES tools/package/lintian-overrides DESTINATION ${CMAKE_INSTALL_DATADIR}/lintian/overrides
    RENAME robocut COMPONENT runtime)
  install(FILES tools/package/lintian-overrides-dev
    DESTINATION ${CMAKE_INSTALL_DATADIR}/lintian/overrides RENAME robocut-dev COMPONENT dev)

  # Every file under /etc/robocut is a conffile: dpkg keeps a local edit across upgrades and asks.
  file(GLOB_RECURSE etc_files CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/firmware_cfg
    ${PROJECT_SOURCE_DIR}/firmware_cfg/*)
  list(FILTER etc_files EXCLUDE REGEX "^systemd/")
  list(SORT etc_files)
  set(conffiles "")
  foreach(f IN LISTS etc_files)
    string(APPEND conffiles "${ROBOCUT_ETC_DEST}/${f}\n")
  endforeach()
  file(WRITE ${deb_dir}/conffiles "${conffiles}")
  foreach(script postinst prerm postrm)
    configure_file(tools/package/${script} ${deb_dir}/${script} COPYONLY)
  endforeach()
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME robocut)
set(CPACK_PACKAGE_VENDOR "The robocut authors")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES TRUE)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "The robocut authors <robocut@example.org>")
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_COMPRESSION_TYPE xz)

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME robocut)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION science)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
# systemd-sysusers and systemd-tmpfiles in the maintainer scripts (deb-systemd-invoke is in the
# essential init-system-helpers), python3
# for the plotting scripts (matplotlib only recommended); the libraries come from
# dpkg-shlibdeps.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "systemd, python3")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_RECOMMENDS "python3-matplotlib")
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION
"force-controlled food cutting with a UR5e arm and a wrist F/T sensor
robocutd is a real-time controller for a UR5e that cuts food with a two-knife
mount: trial cuts and an SVM pick the knife, a 100 Hz force loop cuts the
slices, and a PPO agent or a few-trial tuner adjusts its set-points online.
It talks RTDE, dashboard and primary interface to the arm and Net F/T (UDP) or
ATI CAN to the sensor. The package also ships robocutctl (the command CLI),
robocut-sim (a simulated UR5e, sensor and food speaking the real protocols,
used by robocutd --sim), and the replay, learning, evaluation and calibration
tools. The service is installed but neither enabled nor started.")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA
  "${PROJECT_BINARY_DIR}/package/conffiles;${PROJECT_BINARY_DIR}/package/postinst;${PROJECT_BINARY_DIR}/package/prerm;${PROJECT_BINARY_DIR}/package/postrm")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)

set(CPACK_DEBIAN_DEV_PACKAGE_NAME robocut-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "libeigen3-dev (>= 3.4), libtomlplusplus-dev")
set(CPACK_DEBIAN_DEV_DESCRIPTION
"UR5e RTDE and F/T sensor driver libraries from robocut (development files)
Static libraries, headers and a CMake package (find_package(robocut)) for the
protocol and driver code of robocut: robocut::ur (the RTDE client and codec,
the dashboard and primary-interface clients) and robocut::ft (Net F/T RDT over
UDP, ATI CAN, recorded F/T files, tare and gravity compensation).")
set(CPACK_DEBIAN_DEV_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)

# A package from a tree with another prefix would put the configuration under /usr/etc.
set(CPACK_ROBOCUT_INSTALL_PREFIX "${CMAKE_INSTALL_PREFIX}")
set(CPACK_ROBOCUT_DEB "${ROBOCUT_DEB}")
set(CPACK_PROJECT_CONFIG_FILE ${PROJECT_SOURCE_DIR}/tools/package/cpack-guard.cmake)
include(CPack)
