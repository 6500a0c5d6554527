# A downstream project, as a slicer integrator would write it: it finds an
# installed morphwatt with find_package and links the imported targets.
cmake_minimum_required(VERSION 3.16)
project(morphwatt_consumer C)
find_package(morphwatt 0.1 REQUIRED)
add_executable(consumer_shared consumer.c)
target_link_libraries(consumer_shared PRIVATE morphwatt::morphwatt)
add_executable(consumer_static consumer.c)
target_link_libraries(consumer_static PRIVATE morphwatt::morphwatt_static)
