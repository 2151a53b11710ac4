# libFuzzer targets, one per *_fuzz.cc (each defines LLVMFuzzerTestOneInput). Every build gets
# a replay executable per target that runs the committed corpus (corpus/<target>/) through the
# same harness as a ctest; with PHRI_FUZZ=ON (clang) the fuzzers themselves are built too
# (scripts/fuzz.sh).
file(GLOB PHRI_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cc)
foreach(src ${PHRI_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" target ${name})
  add_executable(${name}_replay ${src} ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cc)
  target_link_libraries(${name}_replay PRIVATE phri_server)
  phri_source_dir_if_used(${src})
  add_test(NAME FuzzCorpus.${target}
           COMMAND ${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(FuzzCorpus.${target} PROPERTIES LABELS server TIMEOUT 300)
  if(PHRI_FUZZ)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE phri_server)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endif()
endforeach()
