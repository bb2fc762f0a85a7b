file(GLOB MLT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mlt_tests ${MLT_TEST_SOURCES})
target_link_libraries(mlt_tests PRIVATE mlt_lib GTest::gtest_main)
target_compile_definitions(mlt_tests PRIVATE MLT_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MLT_BINARY_DIR="${CMAKE_BINARY_DIR}")
# ctest entries: a plain suite per process, the cases of a parameterised suite
# three to a process (tests/group_tests.cmake says why), listed after each build. Kernel
# programs are cached on disk in the build folder (PoCL's cache), so tests in
# separate processes share compiled programs.
set(MLT_TEST_ENTRIES ${CMAKE_CURRENT_BINARY_DIR}/mlt_tests_entries.cmake)
add_custom_command(TARGET mlt_tests POST_BUILD
  COMMAND ${CMAKE_COMMAND} -DTEST_EXE=$<TARGET_FILE:mlt_tests> -DOUT_FILE=${MLT_TEST_ENTRIES}
          -DBIN_DIR=${CMAKE_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/group_tests.cmake
  BYPRODUCTS ${MLT_TEST_ENTRIES}
  VERBATIM)
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${MLT_TEST_ENTRIES})
