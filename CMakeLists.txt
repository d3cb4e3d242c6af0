# The compiled closed loop of linterp (src/linterp/native/csrc), built at install time by
# scikit-build-core. The C sources are also package data: `linterp export --lang c` copies
# the very controller files this builds.
cmake_minimum_required(VERSION 3.15...3.31)
project(linterp_native LANGUAGES NONE)

# Without a C compiler the package installs without the extension and linterp runs its
# numpy engine, saying so in one line (linterp.native.notice_fallback).
include(CheckLanguage)
check_language(C)
if(NOT CMAKE_C_COMPILER)
  message(WARNING "linterp: no C compiler found; the compiled closed loop is not built "
                  "and linterp will run its numpy engine")
  return()
endif()
enable_language(C)

find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(Threads REQUIRED)

set(CSRC src/linterp/native/csrc)
Python_add_library(_loop MODULE WITH_SOABI
  ${CSRC}/_loopmodule.c ${CSRC}/linterp_loop.c ${CSRC}/linterp_li.c
  ${CSRC}/linterp_baselines.c ${CSRC}/linterp_plants.c
  ${CSRC}/linterp_trackers.c)
set_target_properties(_loop PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
# No fast-math and no contraction into fused multiply-adds: the order of operations is
# part of the definition (it follows the numpy reference operation by operation).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_loop PRIVATE -O2 -ffp-contract=off -fno-fast-math -Wall -Wextra)
endif()
target_link_libraries(_loop PRIVATE Threads::Threads)
find_library(MATH_LIBRARY m)
if(MATH_LIBRARY)
  target_link_libraries(_loop PRIVATE ${MATH_LIBRARY})
endif()
install(TARGETS _loop DESTINATION linterp/native)
