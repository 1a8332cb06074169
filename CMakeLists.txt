cmake_minimum_required(VERSION 3.18)
project(kneeopt VERSION 0.1.0 LANGUAGES C)

option(KNEEOPT_BUILD_TESTS "Build the CTest test suite" ON)
option(KNEEOPT_BUILD_BENCH "Build the benchmarks in bench/ (needs libcminpack-dev)" ON)

option(KNEEOPT_WITH_MPI "Spread searches over MPI ranks (Open MPI; docs/mpi.md)" OFF)
option(KNEEOPT_NATIVE "Compile for this machine's processor (-march=native): faster, not portable" OFF)
option(KNEEOPT_FUZZ "Build the libFuzzer targets in tests/fuzz/ (clang only)" OFF)
set(KNEEOPT_SANITIZE "" CACHE STRING
    "Sanitizers for every target: address,undefined or thread (empty: none)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ---------------------------------------------------------------- sanitizers
# Unlike the warnings, these flags are global on purpose: a sanitizer must
# instrument every object of a program (the library, the CLI, the tests,
# the fuzz targets) or it misses accesses and, for threads, reports races
# that are not there.  See README.md, "Sanitizers and fuzzing".
if(KNEEOPT_FUZZ AND NOT KNEEOPT_SANITIZE)
  set(KNEEOPT_SANITIZE address,undefined)
endif()
if(KNEEOPT_SANITIZE)
  string(REPLACE "," ";" _ko_san_list "${KNEEOPT_SANITIZE}")
  foreach(s ${_ko_san_list})
    if(NOT s MATCHES "^(address|undefined|leak|thread)$")
      message(FATAL_ERROR "KNEEOPT_SANITIZE: unknown sanitizer '${s}'; "
                          "expected address, undefined, leak or thread")
    endif()
  endforeach()
  if("thread" IN_LIST _ko_san_list AND "address" IN_LIST _ko_san_list)
    message(FATAL_ERROR "KNEEOPT_SANITIZE: thread and address cannot be combined")
  endif()
  if("thread" IN_LIST _ko_san_list AND NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    # libgomp is not built with TSan, so its barriers look like races
    message(WARNING "KNEEOPT_SANITIZE=thread with ${CMAKE_C_COMPILER_ID}: "
            "gcc's libgomp gives false reports; use clang (libomp + archer)")
  endif()
  set(_ko_san_flags -fsanitize=${KNEEOPT_SANITIZE} -fno-omit-frame-pointer -g)
  if("undefined" IN_LIST _ko_san_list)
    # any undefined behaviour ends the program with an error: CI fails on it
    list(APPEND _ko_san_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${_ko_san_flags})
  add_link_options(${_ko_san_flags})
endif()
if(KNEEOPT_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "KNEEOPT_FUZZ needs clang (libFuzzer): "
                        "configure with CC=clang")
  endif()
  # coverage instrumentation everywhere; libFuzzer's main only in the targets
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS C)
find_package(Threads REQUIRED) # the search's writer thread
find_package(ZLIB REQUIRED)    # the evaluation store's detail texts
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
# The outer optimizers: NLopt (its CMake config is installed by Debian) and
# Ipopt (EPL; through pkg-config).
find_package(NLopt REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
# Knee-simulator trials in MATLAB .mat files (libmatio, BSD-2-Clause).
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

# Warnings are set per target, never globally (house style).
set(KNEEOPT_WARNINGS -Wall -Wextra -Wshadow -Wstrict-prototypes
    -Wmissing-prototypes -Wdouble-promotion)

# ---------------------------------------------------------------- library
file(GLOB_RECURSE KNEEOPT_LIB_SOURCES CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/src/*.c)
list(FILTER KNEEOPT_LIB_SOURCES EXCLUDE REGEX "/src/cli/")
if(NOT KNEEOPT_WITH_MPI)
  list(FILTER KNEEOPT_LIB_SOURCES EXCLUDE REGEX "/src/search/mpi_batch\\.c$")
endif()
configure_file(src/version.h.in ${PROJECT_BINARY_DIR}/generated/kneeopt/version.h)

# The HTML report's script and style, embedded into the library.
set(KNEEOPT_REPORT_ASSETS
    ${PROJECT_SOURCE_DIR}/src/report/assets/report.js
    ${PROJECT_SOURCE_DIR}/src/report/assets/report.css)
add_custom_command(
  OUTPUT ${PROJECT_BINARY_DIR}/generated/report_assets.c
  COMMAND ${CMAKE_COMMAND} -DOUT=${PROJECT_BINARY_DIR}/generated/report_assets.c
          -DASSETS=ko_report_js=${PROJECT_SOURCE_DIR}/src/report/assets/report.js,ko_report_css=${PROJECT_SOURCE_DIR}/src/report/assets/report.css
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${KNEEOPT_REPORT_ASSETS} ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "Embedding the report's script and style"
  VERBATIM)
list(APPEND KNEEOPT_LIB_SOURCES ${PROJECT_BINARY_DIR}/generated/report_assets.c)

add_library(kneeopt ${KNEEOPT_LIB_SOURCES})
add_library(kneeopt::kneeopt ALIAS kneeopt)
target_compile_features(kneeopt PUBLIC c_std_11)
set_target_properties(kneeopt PROPERTIES C_EXTENSIONS OFF)
target_include_directories(kneeopt
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(kneeopt PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
# -march=native lets the compiler use this processor's vector units (e.g.
# AVX-512) in the solver's unrolled 7x7 and 9x9 kernels.  With
# -ffp-contract=off it fuses no multiply-add, so results are the portable
# build's bit for bit; the binary runs only on processors like this one.
if(KNEEOPT_NATIVE)
  target_compile_options(kneeopt PRIVATE -march=native)
endif()
target_compile_definitions(kneeopt PRIVATE _POSIX_C_SOURCE=200809L)
if(KNEEOPT_WITH_MPI)
  # Open MPI (libopenmpi-dev): the ranks of `mpirun -n N kneeopt optimize`.
  # Linked first on purpose: Debian's sequential MUMPS (under Ipopt)
  # exports stubs named MPI_Init, MPI_Comm_rank, MPI_Finalize and
  # MPI_Wtime, and whichever library comes first in the link order gives
  # the program its MPI_Comm_rank (with MUMPS first every rank is rank 0).
  find_package(MPI REQUIRED COMPONENTS C)
  target_link_libraries(kneeopt PUBLIC MPI::MPI_C)
  target_compile_definitions(kneeopt PUBLIC KNEEOPT_WITH_MPI=1)
endif()
target_link_libraries(kneeopt PUBLIC OpenMP::OpenMP_C Threads::Threads PkgConfig::YAML m
                      PRIVATE NLopt::nlopt PkgConfig::IPOPT ZLIB::ZLIB PkgConfig::MATIO)

# ---------------------------------------------------------------- CLI
# The CLI is a library of its own (ko_cli_main) so that tests can run
# commands in-process and check exit codes and messages.
file(GLOB KNEEOPT_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.c)
list(FILTER KNEEOPT_CLI_SOURCES EXCLUDE REGEX "/main\\.c$")
add_library(kneeopt_cli STATIC ${KNEEOPT_CLI_SOURCES})
target_include_directories(kneeopt_cli PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_compile_options(kneeopt_cli PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
target_compile_definitions(kneeopt_cli PRIVATE _POSIX_C_SOURCE=200809L)
target_link_libraries(kneeopt_cli PUBLIC kneeopt::kneeopt)

add_executable(kneeopt_exe src/cli/main.c)
set_target_properties(kneeopt_exe PROPERTIES OUTPUT_NAME kneeopt)
target_compile_options(kneeopt_exe PRIVATE ${KNEEOPT_WARNINGS})
target_compile_definitions(kneeopt_exe PRIVATE _POSIX_C_SOURCE=200809L)
target_link_libraries(kneeopt_exe PRIVATE kneeopt_cli)

# The generator of the synthetic simulator trials (tools/make_trials.c;
# docs/simulate.md): run by hand, not by the tests.
add_executable(kneeopt_make_trials tools/make_trials.c)
target_compile_options(kneeopt_make_trials PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
target_compile_definitions(kneeopt_make_trials PRIVATE _POSIX_C_SOURCE=200809L)
target_link_libraries(kneeopt_make_trials PRIVATE kneeopt::kneeopt PkgConfig::MATIO)

# ---------------------------------------------------------------- install
install(TARGETS kneeopt EXPORT kneeoptTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS kneeopt_exe RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/kneeopt DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/generated/kneeopt/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/kneeopt)
install(EXPORT kneeoptTargets NAMESPACE kneeopt::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/kneeopt)
include(CMakePackageConfigHelpers)
file(WRITE ${PROJECT_BINARY_DIR}/kneeoptConfig.cmake.in
  "@PACKAGE_INIT@\ninclude(CMakeFindDependencyMacro)\n"
  "find_dependency(OpenMP COMPONENTS C)\nfind_dependency(PkgConfig)\n"
  "pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)\n"
  "find_dependency(NLopt)\npkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)\n"
  "find_dependency(Threads)\nfind_dependency(ZLIB)\n"
  "pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)\n"
  "include(\"\${CMAKE_CURRENT_LIST_DIR}/kneeoptTargets.cmake\")\n")
configure_package_config_file(${PROJECT_BINARY_DIR}/kneeoptConfig.cmake.in
  ${PROJECT_BINARY_DIR}/kneeoptConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/kneeopt)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/kneeoptConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/kneeoptConfig.cmake
              ${PROJECT_BINARY_DIR}/kneeoptConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/kneeopt)

# ---------------------------------------------------------------- tests
if(KNEEOPT_BUILD_TESTS)
  enable_testing()
  pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
  pkg_check_modules(EXPAT REQUIRED IMPORTED_TARGET expat)
  file(GLOB KNEEOPT_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/test_*.c)
  foreach(src ${KNEEOPT_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE -Wall -Wextra -ffp-contract=off)
    target_compile_definitions(${name} PRIVATE
      _POSIX_C_SOURCE=200809L
      KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      KO_KNEEOPT_EXE="$<TARGET_FILE:kneeopt_exe>")
    # tests that kill a running search need the real executable
    add_dependencies(${name} kneeopt_exe)
    target_link_libraries(${name} PRIVATE kneeopt_cli PkgConfig::CMOCKA)
    if(name STREQUAL "test_plots")
      # reads the SVGs back as XML (tests only)
      target_link_libraries(${name} PRIVATE PkgConfig::EXPAT)
    endif()
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES
      ENVIRONMENT "CMOCKA_MESSAGE_OUTPUT=STDOUT;OMP_NUM_THREADS=2")
  endforeach()
  # The CLI contract over the fuzz corpora (tests/fuzz/cli_contract.sh): the
  # real executable exits 2 and names the file on every malformed input.
  add_test(NAME cli_contract
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/fuzz/cli_contract.sh
                   $<TARGET_FILE:kneeopt_exe>)
  set_tests_properties(cli_contract PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2")
  if(KNEEOPT_WITH_MPI)
    # mpirun against one process (tests/mpi/test_mpi.c; docs/mpi.md)
    add_executable(test_mpi tests/mpi/test_mpi.c)
    target_include_directories(test_mpi PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_compile_options(test_mpi PRIVATE -ffp-contract=off)
    target_compile_options(test_mpi PRIVATE -Wall -Wextra)
    target_compile_definitions(test_mpi PRIVATE _POSIX_C_SOURCE=200809L
      KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      KO_KNEEOPT_EXE="$<TARGET_FILE:kneeopt_exe>"
      KO_MPIEXEC="${MPIEXEC_EXECUTABLE}")
    add_dependencies(test_mpi kneeopt_exe)
    target_link_libraries(test_mpi PRIVATE kneeopt_cli PkgConfig::CMOCKA)
    add_test(NAME test_mpi COMMAND test_mpi)
    set_tests_properties(test_mpi PROPERTIES TIMEOUT 300
      ENVIRONMENT "CMOCKA_MESSAGE_OUTPUT=STDOUT;OMP_NUM_THREADS=1")
  endif()
  # The report in a browser (tests/browser/report_test.mjs): Debian's
  # chromium driven by playwright-core; skipped (exit 77) when chromium or
  # tests/browser/node_modules is absent (./setup.sh --browser installs them).
  find_program(KNEEOPT_NODE node)
  if(KNEEOPT_NODE)
    add_test(NAME browser_report
             COMMAND ${KNEEOPT_NODE} ${PROJECT_SOURCE_DIR}/tests/browser/report_test.mjs
                     $<TARGET_FILE:kneeopt_exe> ${PROJECT_SOURCE_DIR}
                     ${PROJECT_BINARY_DIR}/browser_report)
  else()
    add_test(NAME browser_report COMMAND sh -c "echo 'SKIP: no node'; exit 77")
  endif()
  set_tests_properties(browser_report PROPERTIES SKIP_RETURN_CODE 77
                       ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 120)
endif()

# ---------------------------------------------------------------- fuzz
if(KNEEOPT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# ---------------------------------------------------------------- bench
if(KNEEOPT_BUILD_BENCH)
  pkg_check_modules(CMINPACK IMPORTED_TARGET cminpack)
  if(CMINPACK_FOUND)
    add_executable(kneeopt_bench bench/bench_sweep.c)
    target_compile_options(kneeopt_bench PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
    target_compile_definitions(kneeopt_bench PRIVATE _POSIX_C_SOURCE=200809L
      KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_libraries(kneeopt_bench PRIVATE kneeopt_cli PkgConfig::CMINPACK)
    add_executable(kneeopt_bench_designs bench/bench_designs.c)
    target_compile_options(kneeopt_bench_designs PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
    target_compile_definitions(kneeopt_bench_designs PRIVATE _POSIX_C_SOURCE=200809L
      KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_libraries(kneeopt_bench_designs PRIVATE kneeopt_cli)
    add_executable(kneeopt_bench_search bench/bench_search.c)
    target_compile_options(kneeopt_bench_search PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
    target_compile_definitions(kneeopt_bench_search PRIVATE _POSIX_C_SOURCE=200809L
      KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_libraries(kneeopt_bench_search PRIVATE kneeopt_cli)
    add_executable(kneeopt_bench_fronts bench/bench_fronts.c)
    target_compile_options(kneeopt_bench_fronts PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
    target_compile_definitions(kneeopt_bench_fronts PRIVATE _POSIX_C_SOURCE=200809L
      KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_libraries(kneeopt_bench_fronts PRIVATE kneeopt_cli)
    if(KNEEOPT_WITH_MPI)
      # the MPI scaling model's inputs (bench/bench_mpi.sh, docs/mpi.md)
      add_executable(kneeopt_bench_mpi bench/bench_mpi.c)
      target_compile_options(kneeopt_bench_mpi PRIVATE ${KNEEOPT_WARNINGS} -ffp-contract=off)
      target_compile_definitions(kneeopt_bench_mpi PRIVATE _POSIX_C_SOURCE=200809L
        KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      target_link_libraries(kneeopt_bench_mpi PRIVATE kneeopt_cli)
    endif()
    add_executable(kneeopt_bench_readers bench/bench_readers.c)
    target_compile_options(kneeopt_bench_readers PRIVATE ${KNEEOPT_WARNINGS})
    target_compile_definitions(kneeopt_bench_readers PRIVATE _POSIX_C_SOURCE=200809L)
    target_link_libraries(kneeopt_bench_readers PRIVATE kneeopt_cli)
  else()
    message(STATUS "cminpack not found: kneeopt_bench is not built")
  endif()
endif()
