# Writes OUTPUT (a header defining SEISTET_REVISION) from `git describe` of SOURCE_DIR, and
# only when it changes, so that builds after a commit name it and others rebuild nothing.
execute_process(
  COMMAND git -C "${SOURCE_DIR}" describe --always --dirty --abbrev=12
  OUTPUT_VARIABLE revision OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE failed)
if(failed OR revision STREQUAL "")
  set(revision "unknown (not built from a git checkout)")
endif()
set(text "#pragma once\n#define SEISTET_REVISION \"${revision}\"\n")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUTPUT}" "${text}")
endif()
