# version.cmake: writes OUT (a header defining MLT_VERSION, the commit the
# source is at: `git describe --always --dirty`, "unknown" outside a checkout)
# at every build, touching it only when the commit changed, so `mlt --version`
# and the outputs' record never name a stale commit.
# In: SRC (the source folder), OUT (the header).
execute_process(COMMAND git -C "${SRC}" describe --always --dirty
                OUTPUT_VARIABLE v OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT v)
  set(v "unknown")
endif()
set(text "#pragma once\n#define MLT_VERSION \"${v}\"\n")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
