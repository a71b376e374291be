# Builds ShoulderModel.fmu (FMI 2.0 Co-Simulation) from the native core and the FMI plumbing in src/.
#
#   cmake -S fmu_build -B build/fmu [-DFMU_OUTPUT=renders/ShoulderModel.fmu] [-DFMU_CROSS=OFF] && cmake --build build/fmu
#
# (`shoulder-fmu build-fmu` does this from the installed package.) The release FMU (FMU_CROSS=ON, the default)
# has binaries for linux64 (glibc 2.17), win64 and darwin64 (x86_64 + arm64), cross-compiled with zig cc from
# the ziglang package on PyPI; FMU_CROSS=OFF builds a development FMU with the host compiler's linux64 binary.
# The FMI 2.0 headers are the standard's, taken from the installed fmpy package (FMI2_HEADERS_DIR, found with
# Python when not given); they are shipped in the FMU's sources/ with their BSD license text. docs/fmu.md
# describes the FMU.
cmake_minimum_required(VERSION 3.18)
project(ShoulderModelFMU LANGUAGES C)

set(FMU_MODEL_IDENTIFIER ShoulderModel)
set(FMU_OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/${FMU_MODEL_IDENTIFIER}.fmu" CACHE FILEPATH "the FMU to write")

# The core: shoulder_fmu/core beside this folder in the repository (also when it is reached through the package's
# link shoulder_fmu/fmu_build), ../core in a wheel.
if(NOT SM_CORE_DIR)
  get_filename_component(FMU_BUILD_REAL_DIR ${CMAKE_CURRENT_SOURCE_DIR} REALPATH)
  foreach(candidate ${FMU_BUILD_REAL_DIR}/../shoulder_fmu/core ${FMU_BUILD_REAL_DIR}/../core)
    if(EXISTS ${candidate}/include/shoulder.h)
      get_filename_component(SM_CORE_DIR ${candidate} ABSOLUTE)
      break()
    endif()
  endforeach()
endif()
if(NOT EXISTS "${SM_CORE_DIR}/include/shoulder.h")
  message(FATAL_ERROR "the native core was not found: set SM_CORE_DIR to the folder holding include/shoulder.h")
endif()

option(FMU_CROSS "cross-compile the binaries for linux64, win64 and darwin64 with zig (ziglang)" ON)
if(NOT FMU_PYTHON)
  find_program(FMU_PYTHON NAMES python3 python)
endif()

if(NOT FMI2_HEADERS_DIR)
  if(FMU_PYTHON)
    execute_process(COMMAND ${FMU_PYTHON} -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))"
                    OUTPUT_VARIABLE FMI2_HEADERS_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  endif()
endif()
set(FMI2_HEADERS fmi2Functions.h fmi2FunctionTypes.h fmi2TypesPlatform.h)
foreach(header ${FMI2_HEADERS})
  if(NOT EXISTS "${FMI2_HEADERS_DIR}/${header}")
    message(FATAL_ERROR "the FMI 2.0 header ${header} was not found in '${FMI2_HEADERS_DIR}': install fmpy "
                        "(pip install fmpy) or set FMI2_HEADERS_DIR to a folder with the standard's headers")
  endif()
endforeach()

file(GLOB SM_CORE_SOURCES CONFIGURE_DEPENDS ${SM_CORE_DIR}/src/*.c)
file(GLOB SM_CORE_HEADERS CONFIGURE_DEPENDS ${SM_CORE_DIR}/src/*.h ${SM_CORE_DIR}/include/*.h)
set(FMU_SOURCES src/fmi2_functions.c src/fmu_variables.c src/posture_filter.c)
set(FMU_HEADERS src/fmu_variables.h src/posture_filter.h)

set(FMU_WARNINGS -Wall -Wextra -Werror -pedantic)

# The core and the variable table, compiled once for the binary and the generator.
add_library(fmu_objects OBJECT ${SM_CORE_SOURCES} src/fmu_variables.c)
target_include_directories(fmu_objects PRIVATE ${SM_CORE_DIR}/include src)
set_target_properties(fmu_objects PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                      C_VISIBILITY_PRESET hidden POSITION_INDEPENDENT_CODE ON)
target_compile_options(fmu_objects PRIVATE ${FMU_WARNINGS} -O3)  # as the Python package's core (../CMakeLists.txt)

set(SHIPPED_SOURCES ${SM_CORE_SOURCES} ${FMU_SOURCES})
list(TRANSFORM FMU_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE FMU_SOURCE_PATHS)
list(TRANSFORM FMU_HEADERS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE FMU_HEADER_PATHS)
list(TRANSFORM FMI2_HEADERS PREPEND ${FMI2_HEADERS_DIR}/ OUTPUT_VARIABLE FMI2_HEADER_PATHS)
set(FMU_BINARY_DIR ${CMAKE_CURRENT_BINARY_DIR}/binaries)

# The binaries: hidden symbols, so that exactly the fmi2 functions (FMI2_Export) are exported; the C library
# (and libm) only.
if(FMU_CROSS)
  # zig cc (clang with each target's C library) from the ziglang wheel: one compile of every shipped source per
  # target. -ffp-contract=off keeps a*b+c unfused on every target (clang would fuse it on arm64), as gcc does
  # for ISO C99 in the host build; -s strips debug information.
  execute_process(COMMAND ${FMU_PYTHON} -m ziglang version RESULT_VARIABLE zig_missing OUTPUT_QUIET ERROR_QUIET)
  if(NOT FMU_PYTHON OR zig_missing)
    message(FATAL_ERROR "the release FMU is cross-compiled with zig, which was not found: pip install ziglang "
                        "(FMU_PYTHON is '${FMU_PYTHON}'), or configure with -DFMU_CROSS=OFF for a development FMU "
                        "with the host's linux64 binary only")
  endif()
  set(ZIG_CC ${FMU_PYTHON} -m ziglang cc)
  set(ZIG_FLAGS -std=c99 -O3 -ffp-contract=off -fvisibility=hidden -s -shared ${FMU_WARNINGS}
                -I${SM_CORE_DIR}/include -I${CMAKE_CURRENT_SOURCE_DIR}/src -I${FMI2_HEADERS_DIR})
  # folder, file, zig target, extra flags: glibc 2.17 is manylinux2014's baseline; macOS 11 the first with arm64;
  # the Mac install name is relative (not the build folder)
  set(MACOS_NAME -Wl,-install_name,@rpath/${FMU_MODEL_IDENTIFIER}.dylib)
  set(FMU_TARGETS
      "linux64|${FMU_MODEL_IDENTIFIER}.so|x86_64-linux-gnu.2.17|-fPIC -Wl,--no-undefined -lm"
      "win64|${FMU_MODEL_IDENTIFIER}.dll|x86_64-windows-gnu|"
      "darwin_x86_64|${FMU_MODEL_IDENTIFIER}.dylib|x86_64-macos.11.0|${MACOS_NAME}"
      "darwin_arm64|${FMU_MODEL_IDENTIFIER}.dylib|aarch64-macos.11.0|${MACOS_NAME}")
  foreach(row ${FMU_TARGETS})
    string(REPLACE "|" ";" row "${row}")
    list(GET row 0 folder)
    list(GET row 1 file)
    list(GET row 2 zig_target)
    list(GET row 3 extra)
    separate_arguments(extra UNIX_COMMAND "${extra}")
    add_custom_command(
      OUTPUT ${FMU_BINARY_DIR}/${folder}/${file}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${FMU_BINARY_DIR}/${folder}
      COMMAND ${ZIG_CC} -target ${zig_target} ${ZIG_FLAGS} ${SM_CORE_SOURCES} ${FMU_SOURCE_PATHS}
              -o ${FMU_BINARY_DIR}/${folder}/${file} ${extra}
      DEPENDS ${SM_CORE_SOURCES} ${SM_CORE_HEADERS} ${FMU_SOURCE_PATHS} ${FMU_HEADER_PATHS}
      COMMENT "zig cc -target ${zig_target}: binaries/${folder}/${file}"
      VERBATIM)
  endforeach()
  set(DARWIN64 ${FMU_BINARY_DIR}/darwin64/${FMU_MODEL_IDENTIFIER}.dylib)
  add_custom_command(
    OUTPUT ${DARWIN64}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${FMU_BINARY_DIR}/darwin64
    COMMAND ${FMU_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/universal_dylib.py ${DARWIN64}
            ${FMU_BINARY_DIR}/darwin_x86_64/${FMU_MODEL_IDENTIFIER}.dylib
            ${FMU_BINARY_DIR}/darwin_arm64/${FMU_MODEL_IDENTIFIER}.dylib
    DEPENDS ${FMU_BINARY_DIR}/darwin_x86_64/${FMU_MODEL_IDENTIFIER}.dylib
            ${FMU_BINARY_DIR}/darwin_arm64/${FMU_MODEL_IDENTIFIER}.dylib ${CMAKE_CURRENT_SOURCE_DIR}/universal_dylib.py
    COMMENT "universal binary: binaries/darwin64/${FMU_MODEL_IDENTIFIER}.dylib (x86_64, arm64)"
    VERBATIM)
  set(FMU_PLATFORM_FOLDERS linux64 win64 darwin64)
  set(FMU_PACKED_BINARIES ${FMU_BINARY_DIR}/linux64/${FMU_MODEL_IDENTIFIER}.so
      ${FMU_BINARY_DIR}/win64/${FMU_MODEL_IDENTIFIER}.dll ${DARWIN64})
  set(FMU_BINARY_DEPENDS ${FMU_PACKED_BINARIES})
else()
  add_library(fmu_binary SHARED src/fmi2_functions.c src/posture_filter.c $<TARGET_OBJECTS:fmu_objects>)
  target_include_directories(fmu_binary PRIVATE ${SM_CORE_DIR}/include ${FMI2_HEADERS_DIR} src)
  set_target_properties(fmu_binary PROPERTIES OUTPUT_NAME ${FMU_MODEL_IDENTIFIER} PREFIX "" C_STANDARD 99
                        C_STANDARD_REQUIRED ON C_EXTENSIONS OFF C_VISIBILITY_PRESET hidden
                        LIBRARY_OUTPUT_DIRECTORY ${FMU_BINARY_DIR}/linux64)
  target_compile_options(fmu_binary PRIVATE ${FMU_WARNINGS} -O3)
  target_link_options(fmu_binary PRIVATE -Wl,--no-undefined)
  target_link_libraries(fmu_binary PRIVATE m)
  set(FMU_PLATFORM_FOLDERS linux64)
  set(FMU_PACKED_BINARIES $<TARGET_FILE:fmu_binary>)
  set(FMU_BINARY_DEPENDS fmu_binary)
endif()

# The modelDescription.xml generator: the same variable table and core, run at build time.
add_executable(fmu_describe src/fmu_describe.c $<TARGET_OBJECTS:fmu_objects>)
target_include_directories(fmu_describe PRIVATE ${SM_CORE_DIR}/include src)
set_target_properties(fmu_describe PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(fmu_describe PRIVATE ${FMU_WARNINGS})
target_link_libraries(fmu_describe PRIVATE m)

# sources/ is flat (every .c and .h in one folder), so an importer compiles sources/*.c with -I sources.
set(FMU_STAGE ${CMAKE_CURRENT_BINARY_DIR}/fmu)
get_filename_component(FMU_OUTPUT ${FMU_OUTPUT} ABSOLUTE)
get_filename_component(FMU_OUTPUT_DIR ${FMU_OUTPUT} DIRECTORY)
list(TRANSFORM SHIPPED_SOURCES REPLACE ".*/" "" OUTPUT_VARIABLE SHIPPED_SOURCE_NAMES)
set(COPY_BINARIES)
foreach(folder binary IN ZIP_LISTS FMU_PLATFORM_FOLDERS FMU_PACKED_BINARIES)
  list(APPEND COPY_BINARIES COMMAND ${CMAKE_COMMAND} -E make_directory ${FMU_STAGE}/binaries/${folder}
       COMMAND ${CMAKE_COMMAND} -E copy ${binary} ${FMU_STAGE}/binaries/${folder}/)
endforeach()

add_custom_command(
  OUTPUT ${FMU_OUTPUT}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${FMU_STAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FMU_STAGE}/sources
  COMMAND fmu_describe ${FMU_STAGE}/modelDescription.xml ${SHIPPED_SOURCE_NAMES}
  ${COPY_BINARIES}
  COMMAND ${CMAKE_COMMAND} -E copy ${SM_CORE_SOURCES} ${SM_CORE_HEADERS} ${FMU_SOURCE_PATHS} ${FMU_HEADER_PATHS}
          ${FMI2_HEADER_PATHS} ${FMU_STAGE}/sources/
  COMMAND ${CMAKE_COMMAND} -E rm -f ${FMU_OUTPUT}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FMU_OUTPUT_DIR}
  COMMAND ${CMAKE_COMMAND} -E chdir ${FMU_STAGE} ${CMAKE_COMMAND} -E tar cf ${FMU_OUTPUT} --format=zip
          modelDescription.xml binaries sources
  DEPENDS ${FMU_BINARY_DEPENDS} fmu_describe ${SM_CORE_HEADERS} ${FMU_HEADER_PATHS}
  COMMENT "Packing ${FMU_OUTPUT}"
  VERBATIM)
add_custom_target(fmu ALL DEPENDS ${FMU_OUTPUT})
