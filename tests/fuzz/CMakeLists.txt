# libFuzzer targets (configure with CC=clang -DKNEEOPT_FUZZ=ON, or the
# `fuzz` preset); run them with tests/fuzz/run_fuzzers.sh.  The library is
# built with -fsanitize=fuzzer-no-link,address,undefined (top level); the
# targets link libFuzzer's main.
foreach(name fuzz_problem fuzz_contact_table fuzz_evaluation_log fuzz_trial_csv)
  add_executable(${name} ${name}.c)
  target_compile_options(${name} PRIVATE ${KNEEOPT_WARNINGS} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE _XOPEN_SOURCE=700
    KO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE kneeopt::kneeopt)
endforeach()
# the trial reader's private header (io/trial_read.h)
target_include_directories(fuzz_trial_csv PRIVATE ${PROJECT_SOURCE_DIR}/src)
