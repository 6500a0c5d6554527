# Test-time fixture of tests/cpp: write the analytic peer meshes with the morphwatt CLI.
#   cmake -DMW_CLI=/path/to/morphwatt -DOUT_DIR=/path/to/dir -P generate_meshes.cmake
# Box 20 x 30 x 50, sphere r = 10 (64 segments), torus R = 30, r = 10 (64
# segments), each as binary STL, ASCII STL, OBJ and OFF; plus the box OBJ
# midpoint-subdivided 3 times.
if(NOT MW_CLI OR NOT OUT_DIR)
  message(FATAL_ERROR "usage: cmake -DMW_CLI=... -DOUT_DIR=... -P generate_meshes.cmake")
endif()
if(NOT EXISTS "${MW_CLI}")
  message(FATAL_ERROR "morphwatt CLI not found at ${MW_CLI} (build the morphwatt_cargo target)")
endif()
file(MAKE_DIRECTORY "${OUT_DIR}")

function(mw)
  execute_process(COMMAND "${MW_CLI}" ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "morphwatt ${ARGN} failed (${rc}): ${out}${err}")
  endif()
endfunction()

set(size_box 20,30,50)
set(size_sphere 10)
set(size_torus 30,10)
foreach(shape box sphere torus)
  set(opts --size ${size_${shape}} --segments 64)
  mw(generate ${shape} "${OUT_DIR}/gen_${shape}.stl" ${opts})
  mw(generate ${shape} "${OUT_DIR}/gen_${shape}_ascii.stl" ${opts} --ascii)
  mw(generate ${shape} "${OUT_DIR}/gen_${shape}.obj" ${opts})
  mw(generate ${shape} "${OUT_DIR}/gen_${shape}.off" ${opts})
endforeach()
mw(convert "${OUT_DIR}/gen_box.obj" "${OUT_DIR}/gen_box_sub3.obj" --subdivide 3)
message(STATUS "peer meshes written to ${OUT_DIR}")
