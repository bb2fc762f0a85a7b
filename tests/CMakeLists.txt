file(GLOB MLT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mlt_tests ${MLT_TEST_SOURCES})
target_link_libraries(mlt_tests PRIVATE mlt_lib GTest::gtest_main)
target_compile_definitions(mlt_tests PRIVATE MLT_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MLT_BINARY_DIR="${CMAKE_BINARY_DIR}")
include(GoogleTest)
# Kernel programs are cached on disk in the build folder (ours and PoCL's), so
# tests in separate processes share compiled programs.
gtest_discover_tests(mlt_tests
  PROPERTIES ENVIRONMENT "MLT_CACHE_DIR=${CMAKE_BINARY_DIR}/cl-cache;POCL_CACHE_DIR=${CMAKE_BINARY_DIR}/pocl-cache"
  DISCOVERY_TIMEOUT 60)
