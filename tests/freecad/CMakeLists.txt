# tests/freecad: the FreeCAD adapter (plugins/freecad) run for real in headless
# freecadcmd against the library and the CLI (added by the top-level
# CMakeLists.txt when MORPHWATT_BUILD_TESTS is ON).
#
#   freecad_headless   plugins/freecad/tests/test_headless.py inside freecadcmd:
#                      pose, grasp space, slice, layer masks and energy compared
#                      with `morphwatt ...` (--json, --masks PNGs), plus the
#                      error paths. Fails (does
#                      not skip) when freecadcmd is missing.
#
#   freecad_gui        plugins/freecad/tests/test_gui.py: FreeCAD's main window on
#                      Qt's offscreen platform, MorphWatt.FCMacro run on no, a
#                      non-mesh and a mesh selection, its task panel's buttons
#                      clicked (message boxes recorded, not shown), a rig
#                      without joint limits, the fields remembered between runs.
#
# Each runs with its own HOME in the build tree, so FreeCAD's user settings stay there.
#
#   ctest --test-dir build -L freecad --output-on-failure
#
# And the adapter's ctypes mirror of the C ABI (plugins/freecad/_morphwatt_abi.py),
# plain Python 3 (no FreeCAD) with the C and C++ compilers:
#
#   python_abi_drift   tools/gen_ctypes.py --check: the committed mirror is what
#                      the generator makes of include/morphwatt.h
#   python_abi_probe   plugins/freecad/tests/test_abi.py: a generated C/C++ probe of
#                      the header (sizes, offsets, constants, signatures) against
#                      the mirror, the library's exported symbols, the generator
#                      on a synthetic header
#
#   ctest --test-dir build -L python --output-on-failure

# MW_CLI and MW_SHARED: the CLI and library of the top-level build's cargo profile.
foreach(name headless gui)
  # One HOME per test: ctest -j runs them at once, and FreeCAD rewrites its
  # user.cfg on exit.
  set(MW_FC_HOME "${CMAKE_CURRENT_BINARY_DIR}/home_${name}")
  file(MAKE_DIRECTORY "${MW_FC_HOME}")
  add_test(NAME freecad_${name}
           COMMAND "${CMAKE_COMMAND}"
                   "-DTEST_SCRIPT=${PROJECT_SOURCE_DIR}/plugins/freecad/tests/test_${name}.py"
                   -P "${CMAKE_CURRENT_SOURCE_DIR}/run_freecadcmd.cmake")
  set_tests_properties(freecad_${name} PROPERTIES
    LABELS freecad
    TIMEOUT 900
    ENVIRONMENT "MORPHWATT_LIB=${MW_SHARED};MORPHWATT_CLI=${MW_CLI};HOME=${MW_FC_HOME};QT_QPA_PLATFORM=offscreen")
endforeach()

# Without a Python 3 found at configure time the tests still run, through
# `python3` on PATH (and fail there when it is missing, rather than vanish).
find_package(Python3 3.8 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  set(Python3_EXECUTABLE python3)
endif()
add_test(NAME python_abi_drift
         COMMAND "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tools/gen_ctypes.py" --check)
add_test(NAME python_abi_probe
         COMMAND "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/plugins/freecad/tests/test_abi.py")
set_tests_properties(python_abi_drift python_abi_probe PROPERTIES LABELS "python;abi" TIMEOUT 300)
set_tests_properties(python_abi_probe PROPERTIES
  ENVIRONMENT "CC=${CMAKE_C_COMPILER};CXX=${CMAKE_CXX_COMPILER};MORPHWATT_LIB=${MW_SHARED}")
