# tests/cpp: the C++ peer harness. `harness MESH` loads MESH with morphwatt (C ABI),
# OpenMesh 9 and CGAL 5.5 and compares counts, closedness, area, volume, AABB and
# face normals (see harness.cpp). One ctest test per mesh file:
#
#   ctest --test-dir build -R peer_ --output-on-failure
#
# Generated shapes (box, sphere, torus as binary STL, ASCII STL, OBJ and OFF) are
# written at test time by the `morphwatt` CLI through the fixture test
# `generate_peer_meshes`; real meshes come from MORPHWATT_TEST_DATA.

# CGAL warns (at the end of configuration, top-level scope) when CMAKE_BUILD_TYPE
# is empty; the harness is built with -O2 whatever the build type.
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE CACHE INTERNAL "")
find_package(CGAL 5.5 REQUIRED)               # header-only; CGAL::CGAL brings GMP/MPFR/Boost
find_package(OpenMesh REQUIRED CONFIG)        # CONFIG: CGAL ships a broken FindOpenMesh

set(MORPHWATT_TEST_DATA "${CMAKE_SOURCE_DIR}/../shared/data/meshes" CACHE PATH
    "Directory of the real test meshes (see its README.md)")
if(NOT IS_DIRECTORY "${MORPHWATT_TEST_DATA}")
  message(WARNING "MORPHWATT_TEST_DATA=${MORPHWATT_TEST_DATA} does not exist: the peer_ tests of real meshes will fail")
endif()

# ---- the harness: ONE translation unit (CGAL TUs take ~15-20 s and 1-2 GB each)
add_executable(morphwatt_peer_harness harness.cpp)
set_target_properties(morphwatt_peer_harness PROPERTIES OUTPUT_NAME harness)
target_compile_features(morphwatt_peer_harness PRIVATE cxx_std_17)
target_compile_options(morphwatt_peer_harness PRIVATE -O2)
target_link_libraries(morphwatt_peer_harness PRIVATE CGAL::CGAL OpenMeshCore OpenMeshTools morphwatt::morphwatt)

# ---- the morphwatt CLI (built with the library by the top-level morphwatt_cargo
# target) generates the analytic shapes.

# ---- fixture: generate the analytic shapes at test time
set(PEER_GEN_DIR "${CMAKE_CURRENT_BINARY_DIR}/generated")
add_test(NAME generate_peer_meshes
         COMMAND "${CMAKE_COMMAND}" -DMW_CLI=${MW_CLI} -DOUT_DIR=${PEER_GEN_DIR}
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/generate_meshes.cmake")
set_tests_properties(generate_peer_meshes PROPERTIES FIXTURES_SETUP peer_meshes LABELS "cpp;peer")

# peer_test(NAME FILE [harness arguments...])
function(peer_test name file)
  add_test(NAME peer_${name} COMMAND morphwatt_peer_harness "${file}" ${ARGN})
  set_tests_properties(peer_${name} PROPERTIES LABELS "cpp;peer" TIMEOUT 600)
endfunction()

# Box 20 x 30 x 50 (every coordinate is a float32 value, so even binary STL is
# exact): volume a*b*c = 30000, area 2(ab + bc + ca) = 6200, to 1e-12.
set(BOX_EXPECT --expect-volume 30000 --expect-area 6200 --expect-rel 1e-12 --expect-closed)
foreach(shape box sphere torus)
  foreach(kind stl ascii_stl obj off)
    if(kind STREQUAL "ascii_stl")
      set(file "${PEER_GEN_DIR}/gen_${shape}_ascii.stl")
    else()
      set(file "${PEER_GEN_DIR}/gen_${shape}.${kind}")
    endif()
    set(extra --expect-closed)
    if(shape STREQUAL "box")
      set(extra ${BOX_EXPECT})
    endif()
    peer_test(gen_${shape}_${kind} "${file}" ${extra})
    set_tests_properties(peer_gen_${shape}_${kind} PROPERTIES FIXTURES_REQUIRED peer_meshes)
  endforeach()
endforeach()
# Midpoint subdivision keeps the surface: the box subdivided 3 times (768 faces)
# still has exactly the box's volume and area.
peer_test(gen_box_sub3_obj "${PEER_GEN_DIR}/gen_box_sub3.obj" ${BOX_EXPECT})
set_tests_properties(peer_gen_box_sub3_obj PROPERTIES FIXTURES_REQUIRED peer_meshes)

# ---- real meshes (closedness from the data README)
set(PEER_REAL_CLOSED
  softfinger_cable.stl softfinger_pneunet_hollow.stl hand_webxr_right.obj hand_smpl_closed.obj
  torus.obj spot.obj armadillo.obj bunny_closed.obj nefertiti_70k.obj koala_100k.obj)
set(PEER_REAL_OPEN
  hand_smpl_lowres_open.obj bunny_stanford_open.obj
  softhand_pisa_palm_right.stl)  # the dirty one: non-manifold, degenerate faces; must not crash, must be open
foreach(f IN LISTS PEER_REAL_CLOSED PEER_REAL_OPEN)
  string(REGEX REPLACE "[^A-Za-z0-9]" "_" name "${f}")
  if(NOT EXISTS "${MORPHWATT_TEST_DATA}/${f}")
    # tests/data (the fallback when ../shared is absent) holds five of them.
    message(STATUS "tests/cpp: ${f} not in ${MORPHWATT_TEST_DATA}; its peer test is not added")
    continue()
  endif()
  if(f IN_LIST PEER_REAL_OPEN)
    peer_test(${name} "${MORPHWATT_TEST_DATA}/${f}" --expect-open)
  else()
    peer_test(${name} "${MORPHWATT_TEST_DATA}/${f}" --expect-closed)
  endif()
endforeach()

# ---- ARAP cross-check: morphwatt morph --method arap --weights cotan against CGAL's
# Surface_mesh_deformation<ORIGINAL_ARAP> on the peerbench constraint set (arap_cgal.cpp:
# `handles` writes it, `compare` deforms with CGAL and measures the distance to morphwatt's
# result). One test per mesh, driven by arap_check.cmake:
#
#   cmake --build build --target morphwatt_arap_check_deps
#   ctest --test-dir build -R peer_arap_ --output-on-failure
find_package(Eigen3 3.3 REQUIRED NO_MODULE)   # Surface_mesh_deformation needs Eigen
include(CGAL_Eigen3_support)                  # defines CGAL::Eigen3_support
add_executable(morphwatt_arap_cgal arap_cgal.cpp)
set_target_properties(morphwatt_arap_cgal PROPERTIES OUTPUT_NAME arap_cgal)
target_compile_features(morphwatt_arap_cgal PRIVATE cxx_std_17)
target_compile_options(morphwatt_arap_cgal PRIVATE -O2)
target_compile_definitions(morphwatt_arap_cgal PRIVATE BOOST_BIND_GLOBAL_PLACEHOLDERS)  # silences a Boost deprecation note
target_link_libraries(morphwatt_arap_cgal PRIVATE CGAL::CGAL CGAL::Eigen3_support)
# Everything the peer_arap_ tests run (both are also in ALL).
add_custom_target(morphwatt_arap_check_deps)
add_dependencies(morphwatt_arap_check_deps morphwatt_arap_cgal morphwatt_cargo)

set(ARAP_ITERATIONS 10)
# The issue asks for rms / diagonal below 1e-3. Measured: 2.9e-15 (armadillo) and
# 1.7e-7 (koala, where morphwatt caps two sliver corners' cotangents at 1000 and
# CGAL does not), so the tests hold morphwatt to 1e-5.
set(ARAP_MAX_REL 1e-5)
set(ARAP_MESHES koala_100k.obj armadillo.obj)   # 50k and 14.6k vertices, closed
foreach(f IN LISTS ARAP_MESHES)
  string(REGEX REPLACE "\\.[^.]*$" "" name "${f}")
  string(REGEX REPLACE "[^A-Za-z0-9]" "_" name "${name}")
  if(NOT EXISTS "${MORPHWATT_TEST_DATA}/${f}")
    message(STATUS "tests/cpp: ${f} not in ${MORPHWATT_TEST_DATA}; peer_arap_${name} is not added")
    continue()
  endif()
  add_test(NAME peer_arap_${name}
           COMMAND "${CMAKE_COMMAND}" -DMW_CLI=${MW_CLI} -DARAP_CGAL=$<TARGET_FILE:morphwatt_arap_cgal>
                   -DMESH=${MORPHWATT_TEST_DATA}/${f} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/arap/${name}
                   -DITER=${ARAP_ITERATIONS} -DMAX_REL=${ARAP_MAX_REL}
                   -P "${CMAKE_CURRENT_SOURCE_DIR}/arap_check.cmake")
  set_tests_properties(peer_arap_${name} PROPERTIES LABELS "cpp;peer" TIMEOUT 600)
endforeach()

# ---- MVEE cross-check: `morphwatt mvee --tol 1e-7` against CGAL's
# Approximate_min_ellipsoid_d at eps 1e-3 on the same points (mvee_cgal.cpp; the volumes
# must agree within the two certificates, see mvee_check.cmake). Inputs: peerbench's
# Gaussian and ellipsoid-surface generators (20k points each, written at test time) and
# the hand mesh's vertices.
#
#   cmake --build build --target morphwatt_mvee_check_deps
#   ctest --test-dir build -R peer_mvee_ --output-on-failure
add_executable(morphwatt_mvee_cgal mvee_cgal.cpp)
set_target_properties(morphwatt_mvee_cgal PROPERTIES OUTPUT_NAME mvee_cgal)
target_compile_features(morphwatt_mvee_cgal PRIVATE cxx_std_17)
target_compile_options(morphwatt_mvee_cgal PRIVATE -O2)
target_link_libraries(morphwatt_mvee_cgal PRIVATE CGAL::CGAL)
add_custom_target(morphwatt_mvee_check_deps)
add_dependencies(morphwatt_mvee_check_deps morphwatt_mvee_cgal morphwatt_cargo)

set(MVEE_CGAL_EPS 1e-3)
set(MVEE_MW_TOL 1e-7)
set(MVEE_INPUTS "gauss=gen:gauss:20000" "surf=gen:surf:20000")
if(EXISTS "${MORPHWATT_TEST_DATA}/hand_webxr_right.obj")
  list(APPEND MVEE_INPUTS "hand_webxr_right=${MORPHWATT_TEST_DATA}/hand_webxr_right.obj")
else()
  message(STATUS "tests/cpp: hand_webxr_right.obj not in ${MORPHWATT_TEST_DATA}; peer_mvee_hand_webxr_right is not added")
endif()
foreach(entry IN LISTS MVEE_INPUTS)
  string(REGEX REPLACE "=.*$" "" name "${entry}")
  string(REGEX REPLACE "^[^=]*=" "" input "${entry}")
  add_test(NAME peer_mvee_${name}
           COMMAND "${CMAKE_COMMAND}" -DMW_CLI=${MW_CLI} -DMVEE_CGAL=$<TARGET_FILE:morphwatt_mvee_cgal>
                   -DINPUT=${input} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/mvee/${name}
                   -DEPS=${MVEE_CGAL_EPS} -DMW_TOL=${MVEE_MW_TOL}
                   -P "${CMAKE_CURRENT_SOURCE_DIR}/mvee_check.cmake")
  set_tests_properties(peer_mvee_${name} PROPERTIES LABELS "cpp;peer" TIMEOUT 600)
endforeach()

# ---- Slicer cross-check: mw_slice (C ABI) against CGAL's Polygon_mesh_slicer on the same
# welded surface, every layer: the same number of closed loops, the loops' |area| to 1e-9
# relative, and morphwatt's signed layer area (Eq 31) against the even-odd area of CGAL's
# loops (slicer_cgal.cpp).
#
#   ctest --test-dir build -R peer_slice_ --output-on-failure
add_executable(morphwatt_slicer_cgal slicer_cgal.cpp)
set_target_properties(morphwatt_slicer_cgal PROPERTIES OUTPUT_NAME slicer_cgal)
target_compile_features(morphwatt_slicer_cgal PRIVATE cxx_std_17)
target_compile_options(morphwatt_slicer_cgal PRIVATE -O2)
target_link_libraries(morphwatt_slicer_cgal PRIVATE CGAL::CGAL morphwatt::morphwatt)
set(SLICE_LAYERS 250)
set(SLICE_MESHES koala_100k.obj hand_webxr_right.obj hand_smpl_closed.obj armadillo.obj
    bunny_closed.obj spot.obj torus.obj softfinger_cable.stl softfinger_pneunet_hollow.stl)
foreach(f IN LISTS SLICE_MESHES)
  string(REGEX REPLACE "\\.[^.]*$" "" name "${f}")
  string(REGEX REPLACE "[^A-Za-z0-9]" "_" name "${name}")
  if(NOT EXISTS "${MORPHWATT_TEST_DATA}/${f}")
    message(STATUS "tests/cpp: ${f} not in ${MORPHWATT_TEST_DATA}; peer_slice_${name} is not added")
    continue()
  endif()
  add_test(NAME peer_slice_${name}
           COMMAND morphwatt_slicer_cgal "${MORPHWATT_TEST_DATA}/${f}" ${SLICE_LAYERS} --rel 1e-9)
  set_tests_properties(peer_slice_${name} PROPERTIES LABELS "cpp;peer" TIMEOUT 600)
endforeach()
