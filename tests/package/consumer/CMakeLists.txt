# An outside project using the installed vipsodom package (checked by ctest: package.*).
cmake_minimum_required(VERSION 3.22)
project(vipsodom_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(vipsodom REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE vipsodom::graph vipsodom::factors)
