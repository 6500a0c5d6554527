# tests/freecad: the FreeCAD adapter (plugins/freecad) run for real in headless
# freecadcmd against the library and the CLI (added by the top-level
# CMakeLists.txt when MORPHWATT_BUILD_TESTS is ON).
#
#   freecad_headless   plugins/freecad/tests/test_headless.py inside freecadcmd:
#                      pose, grasp space, slice and energy compared with
#                      `morphwatt ... --json`, plus the error paths. Fails (does
#                      not skip) when freecadcmd is missing.
#
#   ctest --test-dir build -L freecad --output-on-failure

set(MW_CLI "${MORPHWATT_CARGO_TARGET_DIR}/release/morphwatt${CMAKE_EXECUTABLE_SUFFIX}")

add_test(NAME freecad_headless
         COMMAND "${CMAKE_COMMAND}"
                 "-DTEST_SCRIPT=${PROJECT_SOURCE_DIR}/plugins/freecad/tests/test_headless.py"
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/run_freecadcmd.cmake")
set_tests_properties(freecad_headless PROPERTIES
  LABELS freecad
  TIMEOUT 900
  ENVIRONMENT "MORPHWATT_LIB=${MW_SHARED};MORPHWATT_CLI=${MW_CLI}")
