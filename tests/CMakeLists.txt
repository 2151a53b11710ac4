# One test executable per *_test.cc file, so each suite builds and runs on its own.
# Files named *_slow_test.cc get the label "slow" (left out of the sanitizer run).

# The checkout's path (PHRI_SOURCE_DIR) only for the sources that read files from it, so that a
# clone at another path recompiles those alone.
function(phri_source_dir_if_used src)
  file(STRINGS ${src} uses REGEX "PHRI_SOURCE_DIR")
  if(uses)
    set_source_files_properties(${src} PROPERTIES
                                COMPILE_DEFINITIONS PHRI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endfunction()
# The commit phri is built from (PHRI_COMMIT, the root CMakeLists.txt) likewise, for the suites
# that compare a job's provenance with it.
function(phri_commit_if_used src)
  file(STRINGS ${src} uses REGEX "PHRI_COMMIT")
  if(uses)
    set_property(SOURCE ${src} APPEND PROPERTY COMPILE_DEFINITIONS PHRI_COMMIT="${PHRI_COMMIT}")
  endif()
endfunction()
function(phri_test_labels src out)
  if(src MATCHES "_slow_test\\.cc$")
    # gtest_discover_tests keeps a single label only, so slow suites carry just "slow".
    set(${out} "slow" PARENT_SCOPE)
  else()
    set(${out} "${ARGV2}" PARENT_SCOPE)
  endif()
endfunction()
file(GLOB PHRI_ENGINE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/engine/*_test.cc)
foreach(src ${PHRI_ENGINE_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE phri_engine GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${PHRI_EIGEN_KERNEL_WARNINGS})
  phri_source_dir_if_used(${src})
  phri_test_labels(${src} labels engine)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${labels}")
endforeach()

add_subdirectory(fuzz)

file(GLOB PHRI_SERVER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*_test.cc)
foreach(src ${PHRI_SERVER_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE phri_server GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(${name} phri)  # found next to the tests' folder (phri_binary.h)
  phri_source_dir_if_used(${src})
  phri_commit_if_used(${src})
  phri_test_labels(${src} labels server)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${labels}")
endforeach()

# The include direction of README's layout: no server folder includes one above it, the engine
# nothing of the server (scripts/check-layers.py).
find_program(PHRI_PYTHON3 python3)
if(PHRI_PYTHON3)
  add_test(NAME include_layers
           COMMAND ${PHRI_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/check-layers.py ${PROJECT_SOURCE_DIR})
  set_tests_properties(include_layers PROPERTIES LABELS server)
  # Every relative link and backticked repository path of README.md and docs/ exists.
  add_test(NAME doc_links
           COMMAND ${PHRI_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_links.py ${PROJECT_SOURCE_DIR})
  set_tests_properties(doc_links PROPERTIES LABELS server)
endif()

# The Python client (clients/python) against a real server, with Debian's Python, where
# scripts/setup.sh installs pandas and PyTorch (docs/python.md; about 20 s).
find_program(PHRI_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(PHRI_DEBIAN_PYTHON3)
  add_test(NAME python_client
           COMMAND ${PHRI_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/python_client_test.py
                   $<TARGET_FILE:phri>)
  set_tests_properties(python_client PROPERTIES LABELS slow TIMEOUT 300)
endif()

# scripts/reproduce.sh end to end on the smoke preset (about 35 s on two cores).
add_test(NAME reproduce_smoke
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/reproduce_test.sh $<TARGET_FILE:phri>)
set_tests_properties(reproduce_smoke PROPERTIES LABELS slow TIMEOUT 180)
