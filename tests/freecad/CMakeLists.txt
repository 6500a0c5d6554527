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
