# morphwatt: builds the Rust library with cargo and exposes it to CMake as the
# imported target morphwatt::morphwatt (shared) and morphwatt::morphwatt_static.
#
#   cmake -S . -B build -DMORPHWATT_BUILD_TESTS=ON && cmake --build build -j2
#   ctest --test-dir build --output-on-failure
#   cmake --install build --prefix /usr/local
#
# Consumers: find_package(morphwatt REQUIRED) + target_link_libraries(app
# PRIVATE morphwatt::morphwatt), or pkg-config --cflags --libs morphwatt.
cmake_minimum_required(VERSION 3.16)
project(morphwatt VERSION 0.1.0 LANGUAGES C CXX)

option(MORPHWATT_BUILD_TESTS "Build the C test and the C++ peer harness (needs CGAL, OpenMesh)" OFF)
# cargo's own variable when set (as plain cargo builds honour it), else target/.
if(DEFINED ENV{CARGO_TARGET_DIR} AND NOT "$ENV{CARGO_TARGET_DIR}" STREQUAL "")
  set(MW_DEFAULT_TARGET_DIR "$ENV{CARGO_TARGET_DIR}")
else()
  set(MW_DEFAULT_TARGET_DIR "${CMAKE_CURRENT_SOURCE_DIR}/target")
endif()
set(MORPHWATT_CARGO_TARGET_DIR "${MW_DEFAULT_TARGET_DIR}" CACHE PATH
    "cargo's target directory (default: $CARGO_TARGET_DIR, else target/; shared with plain cargo builds so the library is built once)")
option(MORPHWATT_INSTALL_STRIPPED "Strip the debug information from the installed libraries and CLI" ON)

find_program(CARGO cargo HINTS "$ENV{HOME}/.cargo/bin" REQUIRED)
include(GNUInstallDirs)

# The cargo profile of the library (and of the CLI the tests use). tests/run
# passes `ci`, the profile its cargo build and cargo test already used, so the
# library is not compiled a second time; installs keep the default `release`.
set(MORPHWATT_CARGO_PROFILE "release" CACHE STRING "cargo profile to build the library with (release, profiling, ci, dev)")
if(MORPHWATT_CARGO_PROFILE STREQUAL "dev")
  set(MW_PROFILE_DIR debug)   # cargo's directory for the dev profile
else()
  set(MW_PROFILE_DIR "${MORPHWATT_CARGO_PROFILE}")
endif()
set(MW_LIB_DIR "${MORPHWATT_CARGO_TARGET_DIR}/${MW_PROFILE_DIR}")
# The CLI of the same build (built by tests/cpp, used by the peer and FreeCAD tests).
set(MW_CLI "${MW_LIB_DIR}/morphwatt${CMAKE_EXECUTABLE_SUFFIX}")
set(MW_SHARED "${MW_LIB_DIR}/${CMAKE_SHARED_LIBRARY_PREFIX}morphwatt${CMAKE_SHARED_LIBRARY_SUFFIX}")
set(MW_STATIC "${MW_LIB_DIR}/${CMAKE_STATIC_LIBRARY_PREFIX}morphwatt${CMAKE_STATIC_LIBRARY_SUFFIX}")
file(GLOB_RECURSE MW_RUST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.rs")

# One cargo build of the library (shared and static) and the CLI. cargo decides
# itself whether anything needs rebuilding; the DEPENDS list only tells CMake
# when to ask it.
add_custom_command(
  OUTPUT "${MW_SHARED}" "${MW_STATIC}" "${MW_CLI}"
  COMMAND "${CARGO}" build --profile "${MORPHWATT_CARGO_PROFILE}" --lib --bin morphwatt --locked
          --manifest-path "${CMAKE_CURRENT_SOURCE_DIR}/Cargo.toml"
          --target-dir "${MORPHWATT_CARGO_TARGET_DIR}"
  DEPENDS ${MW_RUST_SOURCES} "${CMAKE_CURRENT_SOURCE_DIR}/Cargo.toml" "${CMAKE_CURRENT_SOURCE_DIR}/Cargo.lock"
  WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
  COMMENT "cargo build --profile ${MORPHWATT_CARGO_PROFILE} --lib --bin morphwatt"
  USES_TERMINAL)
add_custom_target(morphwatt_cargo ALL DEPENDS "${MW_SHARED}" "${MW_STATIC}" "${MW_CLI}")

find_package(Threads REQUIRED)
# What a Rust staticlib needs from the system (cargo rustc -- --print native-static-libs).
set(MW_STATIC_DEPS Threads::Threads ${CMAKE_DL_LIBS} m rt util)

add_library(morphwatt_shared SHARED IMPORTED GLOBAL)
set_target_properties(morphwatt_shared PROPERTIES
  IMPORTED_LOCATION "${MW_SHARED}"
  IMPORTED_NO_SONAME TRUE
  INTERFACE_INCLUDE_DIRECTORIES "${CMAKE_CURRENT_SOURCE_DIR}/include")
add_dependencies(morphwatt_shared morphwatt_cargo)
add_library(morphwatt::morphwatt ALIAS morphwatt_shared)

add_library(morphwatt_static STATIC IMPORTED GLOBAL)
set_target_properties(morphwatt_static PROPERTIES
  IMPORTED_LOCATION "${MW_STATIC}"
  INTERFACE_INCLUDE_DIRECTORIES "${CMAKE_CURRENT_SOURCE_DIR}/include"
  INTERFACE_LINK_LIBRARIES "${MW_STATIC_DEPS}")
add_dependencies(morphwatt_static morphwatt_cargo)
add_library(morphwatt::morphwatt_static ALIAS morphwatt_static)

# ---- install: header, libraries, CMake package config, pkg-config file ----
install(FILES include/morphwatt.h DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(FILES "${MW_SHARED}" "${MW_STATIC}" DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(PROGRAMS "${MW_CLI}" DESTINATION "${CMAKE_INSTALL_BINDIR}")
# The installed files carry no debug information unless
# MORPHWATT_INSTALL_STRIPPED=OFF (with MORPHWATT_CARGO_PROFILE=profiling, the
# release build with debug information; the release and ci profiles have none
# for the dependencies).
if(MORPHWATT_INSTALL_STRIPPED AND CMAKE_STRIP)
  get_filename_component(MW_SHARED_NAME "${MW_SHARED}" NAME)
  get_filename_component(MW_STATIC_NAME "${MW_STATIC}" NAME)
  get_filename_component(MW_CLI_NAME "${MW_CLI}" NAME)
  install(CODE "
    set(_dest \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}\")
    foreach(_f \"${CMAKE_INSTALL_LIBDIR}/${MW_SHARED_NAME}\" \"${CMAKE_INSTALL_LIBDIR}/${MW_STATIC_NAME}\" \"${CMAKE_INSTALL_BINDIR}/${MW_CLI_NAME}\")
      execute_process(COMMAND \"${CMAKE_STRIP}\" --strip-debug \"\${_dest}/\${_f}\" RESULT_VARIABLE _rc)
      if(NOT _rc EQUAL 0)
        message(FATAL_ERROR \"strip --strip-debug \${_dest}/\${_f} failed (\${_rc})\")
      endif()
    endforeach()")
endif()
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/morphwatt-config.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/morphwatt-config.cmake"
  INSTALL_DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/morphwatt"
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR CMAKE_INSTALL_LIBDIR)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/morphwatt-config-version.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/morphwatt-config.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/morphwatt-config-version.cmake"
        DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/morphwatt")
configure_file(cmake/morphwatt.pc.in "${CMAKE_CURRENT_BINARY_DIR}/morphwatt.pc" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/morphwatt.pc" DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig")

if(MORPHWATT_BUILD_TESTS)
  # Real meshes: the shared set beside the checkout when present, else the five
  # small ones kept in tests/data.
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data/meshes/stats.json")
    set(MW_DEFAULT_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data/meshes")
  else()
    set(MW_DEFAULT_DATA "${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
  endif()
  set(MORPHWATT_TEST_DATA "${MW_DEFAULT_DATA}" CACHE PATH "Directory of the real test meshes")
  message(STATUS "morphwatt: test meshes from ${MORPHWATT_TEST_DATA}")
  enable_testing()
  add_subdirectory(tests/c)
  add_subdirectory(tests/cpp)
  add_subdirectory(tests/freecad)
endif()
