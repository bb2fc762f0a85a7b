cmake_minimum_required(VERSION 3.20)
project(mlt LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(OpenCL REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenImageIO REQUIRED)
# Debian 12's OpenImageIO config lists /usr/include/opencv4 even without OpenCV
# installed; drop include paths that do not exist rather than pull in OpenCV.
get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
set(_oiio_keep)
foreach(_d ${_oiio_inc})
  if(EXISTS "${_d}")
    list(APPEND _oiio_keep "${_d}")
  endif()
endforeach()
set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_keep}")
find_package(TinyGLTF REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
# MPI is optional: found (Debian's openmpi-bin, libopenmpi-dev) → `mpirun -np N
# mlt render ...` renders one image over N ranks (host/dist/cluster.h).
find_package(MPI COMPONENTS CXX)

# Kernel sources are embedded into the library at build time.
file(GLOB_RECURSE MLT_KERNEL_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/kernels/*.cl ${CMAKE_SOURCE_DIR}/kernels/*.h)
set(MLT_EMBEDDED ${CMAKE_BINARY_DIR}/generated/kernel_sources_embedded.cpp)
add_custom_command(
  OUTPUT ${MLT_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DKERNEL_DIR=${CMAKE_SOURCE_DIR}/kernels -DOUT=${MLT_EMBEDDED} -P ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${MLT_KERNEL_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels")

# host/: app/ (the mlt command, bench), scene/ (glTF, lights, environment, BVH),
# device/ (OpenCL devices, programs, the scene's buffers), film/ (film, image
# output, error metrics), integrators/ (pt, bdpt, pssmlt, mmlt, pmc and the
# chain pipeline), dist/ (one render over MPI ranks).
file(GLOB_RECURSE MLT_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/host/*.cpp)
list(REMOVE_ITEM MLT_LIB_SOURCES ${CMAKE_SOURCE_DIR}/host/app/cli.cpp)
add_library(mlt_lib STATIC ${MLT_LIB_SOURCES} ${MLT_EMBEDDED})
target_include_directories(mlt_lib PUBLIC ${CMAKE_SOURCE_DIR}/host ${CMAKE_SOURCE_DIR}/host/app
                           ${CMAKE_SOURCE_DIR}/host/scene ${CMAKE_SOURCE_DIR}/host/device ${CMAKE_SOURCE_DIR}/host/film
                           ${CMAKE_SOURCE_DIR}/host/integrators ${CMAKE_SOURCE_DIR}/host/dist ${CMAKE_SOURCE_DIR}/kernels)
target_compile_definitions(mlt_lib PUBLIC CL_TARGET_OPENCL_VERSION=120)
target_compile_definitions(mlt_lib PRIVATE MLT_SOURCE_DIR_STR="${CMAKE_SOURCE_DIR}")
target_link_libraries(mlt_lib PUBLIC OpenCL::OpenCL embree OpenImageIO::OpenImageIO TinyGLTF::TinyGLTF Threads::Threads)
target_compile_options(mlt_lib PRIVATE -Wall -Wextra -Wno-unused-parameter)
if(MPI_CXX_FOUND)
  target_compile_definitions(mlt_lib PUBLIC MLT_HAVE_MPI=1)
  target_link_libraries(mlt_lib PUBLIC MPI::MPI_CXX)
  message(STATUS "MPI found: mlt renders over MPI ranks")
else()
  message(STATUS "MPI not found: mlt runs as one process")
endif()

add_executable(mlt host/app/cli.cpp)
target_link_libraries(mlt PRIVATE mlt_lib)
target_compile_definitions(mlt PRIVATE MLT_DEFAULT_SCENE="${CMAKE_SOURCE_DIR}/scenes/cornell.gltf")
# mlt --version and the outputs' record: the commit, checked at every build (cmake/version.cmake)
set(MLT_VERSION_HEADER ${CMAKE_BINARY_DIR}/generated/mlt_version.h)
add_custom_target(mlt_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${MLT_VERSION_HEADER} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${MLT_VERSION_HEADER}
  COMMENT "Checking the commit for mlt --version")
add_dependencies(mlt mlt_version)
target_include_directories(mlt PRIVATE ${CMAKE_BINARY_DIR}/generated)

enable_testing()
add_subdirectory(tests)
