# The phri binary: command line, HTTP API, SQLite store and job executor over the engine.
file(GLOB_RECURSE PHRI_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM PHRI_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(phri_server STATIC ${PHRI_SERVER_SOURCES})
target_include_directories(phri_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(phri_server PUBLIC PHRI_VERSION="${PROJECT_VERSION}")
# The checkout's path only where it is used (the default web and migrations folders), so that a
# clone elsewhere recompiles one file, not every file that includes the server's headers.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cli/serve_command.cc
  PROPERTIES COMPILE_DEFINITIONS PHRI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The commit likewise (it changes with every commit): only the file that reports it.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/jobs/provenance.cc
  PROPERTIES COMPILE_DEFINITIONS PHRI_COMMIT="${PHRI_COMMIT}")
target_link_libraries(phri_server
  PUBLIC phri_engine CLI11::CLI11 PkgConfig::SQLITE3 PkgConfig::LIBARCHIVE PkgConfig::HTTPLIB
  Threads::Threads)
add_executable(phri main.cc)
target_link_libraries(phri PRIVATE phri_server)
set_target_properties(phri PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
