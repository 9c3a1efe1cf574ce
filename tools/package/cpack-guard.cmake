# Read by cpack before it packages: refuse a tree the package cannot come from (tools/package.cmake).
if(NOT CPACK_ROBOCUT_INSTALL_PREFIX STREQUAL "/usr" OR NOT CPACK_ROBOCUT_DEB)
  message(FATAL_ERROR "robocut: the Debian package is built from a tree configured with "
    "-DCMAKE_INSTALL_PREFIX=/usr -DROBOCUT_DEB=ON (this one: prefix "
    "'${CPACK_ROBOCUT_INSTALL_PREFIX}', ROBOCUT_DEB '${CPACK_ROBOCUT_DEB}'). Run tools/package.sh.")
endif()
