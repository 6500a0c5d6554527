# Runs TEST_SCRIPT inside headless freecadcmd (ctest test freecad_headless).
# freecadcmd exits 0 after an uncaught exception in a script file, so the
# script is exec()'d from -c (an exception then exits 1), and the test also
# requires the script's own final marker line. freecadcmd is looked up at test
# time; missing, the test fails.
cmake_minimum_required(VERSION 3.16)
if(NOT TEST_SCRIPT)
  message(FATAL_ERROR "run_freecadcmd.cmake: pass -DTEST_SCRIPT=<path>")
endif()
find_program(FREECADCMD NAMES freecadcmd FreeCADCmd)
if(NOT FREECADCMD)
  message(FATAL_ERROR "freecadcmd not found: install FreeCAD's headless command "
                      "(Debian: apt-get install --no-install-recommends freecad-python3; tests/run does)")
endif()
foreach(var MORPHWATT_LIB MORPHWATT_CLI)
  if(NOT EXISTS "$ENV{${var}}")
    message(FATAL_ERROR "${var}=$ENV{${var}} does not exist: build the CMake project (or cargo build --release) first")
  endif()
endforeach()
execute_process(
  # No semicolon in the -c text: CMake would split the argument there.
  COMMAND "${FREECADCMD}" -c "__file__ = r'''${TEST_SCRIPT}'''\nexec(compile(open(__file__).read(), __file__, 'exec'))"
  INPUT_FILE /dev/null
  RESULT_VARIABLE rc
  OUTPUT_VARIABLE out
  ERROR_VARIABLE err)
message("${out}")
if(err)
  message("stderr:\n${err}")
endif()
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "freecadcmd exited with ${rc}")
endif()
if(NOT out MATCHES "MORPHWATT_FREECAD_TEST PASS")
  message(FATAL_ERROR "no 'MORPHWATT_FREECAD_TEST PASS' line: the test script did not finish")
endif()
