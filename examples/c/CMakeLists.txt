# Build print_energy against an installed morphwatt:
#   cmake -S examples/c -B build-example -DCMAKE_PREFIX_PATH=/usr/local
#   cmake --build build-example && build-example/print_energy part.stl pla
cmake_minimum_required(VERSION 3.16)
project(morphwatt_example C)
find_package(morphwatt 0.1 REQUIRED)
add_executable(print_energy print_energy.c)
target_link_libraries(print_energy PRIVATE morphwatt::morphwatt)
# The same program linked statically (no libmorphwatt.so needed at run time).
add_executable(print_energy_static print_energy.c)
target_link_libraries(print_energy_static PRIVATE morphwatt::morphwatt_static)
