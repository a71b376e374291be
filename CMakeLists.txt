cmake_minimum_required(VERSION 3.18)
project(shoulder_fmu LANGUAGES C)

# The native core: C99, libc/libm only, warnings are errors, only the sm_ API is exported.
file(GLOB SM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shoulder_fmu/core/src/*.c)
add_library(shoulder_core SHARED ${SM_CORE_SOURCES})
target_include_directories(shoulder_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/shoulder_fmu/core/include)
target_compile_definitions(shoulder_core PRIVATE SM_BUILDING_LIBRARY)
set_target_properties(shoulder_core PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                      C_VISIBILITY_PRESET hidden)
# -O3 inlines the solver's small dot/axpy kernels (93 % of a frame's instructions are in sm_ipm_solve) and
# -fno-semantic-interposition lets calls between exported functions (sm_run -> sm_step, ...) be direct: 7 % fewer
# instructions per frame (callgrind) and 8-13 % more frames/s than -O2 (docs/benchmarks.md). Neither changes
# floating-point results (no -ffast-math; ISO C99 keeps -ffp-contract=off).
target_compile_options(shoulder_core PRIVATE -Wall -Wextra -Werror -pedantic -O3 -fno-semantic-interposition)
target_link_libraries(shoulder_core PRIVATE m)

if(SKBUILD)
  # The rest of the package is its folder: shoulder_fmu/fmu_build, shoulder_fmu/data/bones and the adapters are
  # symbolic links to the repository's folders (pyproject.toml), which a wheel copies.
  install(TARGETS shoulder_core LIBRARY DESTINATION shoulder_fmu)
endif()
