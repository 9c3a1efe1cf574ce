# Writes the version source with the current git hash, at build time (not configure time), and
# only when its text changes, so a commit after configuring is reflected in logs and `version`
# replies without relinking everything on every build. A tree with uncommitted changes to tracked
# files is marked "-dirty". Called as: cmake -DSRC=.. -DIN=.. -DOUT=.. -DVERSION=.. -P this file.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${SRC}
  OUTPUT_VARIABLE ROBOCUT_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT ROBOCUT_GIT_HASH)
  set(ROBOCUT_GIT_HASH "unknown")
else()
  execute_process(COMMAND git diff --quiet HEAD -- WORKING_DIRECTORY ${SRC}
    RESULT_VARIABLE dirty ERROR_QUIET)
  if(NOT dirty EQUAL 0)
    string(APPEND ROBOCUT_GIT_HASH "-dirty")
  endif()
endif()
set(PROJECT_VERSION ${VERSION})
configure_file(${IN} ${OUT}.tmp @ONLY)
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUT}.tmp)
